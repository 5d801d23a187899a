"""The vehicle's state estimator: an extended Kalman filter on the controller's (nominal)
plant model, driven by the inputs actually sent to the rotors.

The mean is predicted with the nominal plant kernel (:func:`quadcbf.kernels.plant.integrate`,
one RK4 step a tick, the maths once); the covariance with the Jacobian ``A = ∂f/∂x`` of the
same dynamics, ``F = I + A dt + A² dt²/2``, and white-acceleration process noise on
``(y, ẏ)``, ``(z, ż)`` (σ_a) and ``(φ, φ̇)`` (σ_r). The measurement is the full noisy state,
``H = I``. Latency: the filter runs at the measurements' time stamps; :func:`propagate`
carries an estimate forward through the known inputs to the time the controller's command
will act (sensing + actuation latency).

With ``sigma_disturbance`` the state is augmented with a constant acceleration bias
``d = (d_y, d_z)`` (``ÿ = f_y(x, u) + d_y``, ``z̈ = f_z(x, u) + d_z``, ``ḋ`` white of intensity
σ_d): it absorbs a mass error, a steady wind or drag. As ``y, ẏ, z, ż`` do not enter ``f``,
the bias superposes exactly on the nominal step (:func:`add_bias`: ``p += d τ²/2``,
``v += d τ``, which is also what RK4 does with it), and ``A`` gains ``∂v̇/∂d = I``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from quadcbf.estimation.kalman import predict
from quadcbf.estimation.kalman import update
from quadcbf.estimation.kalman import white_acceleration
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import PlantParam
from quadcbf.kernels.layout import State
from quadcbf.kernels.plant import integrate

Array = NDArray[np.float64]


@njit(cache=True, error_model="numpy")
def propagate(x, inputs, first, count, dt, plant):  # type: ignore[no-untyped-def]
    """``x`` carried forward in place by ``count`` ticks of ``dt``, the applied inputs
    ``inputs[first + j] = (u1, u2)`` held over tick ``j`` (nominal plant, RK4)."""
    for j in range(count):
        integrate(x, inputs[first + j, 0], inputs[first + j, 1], dt, 1, plant)


#: Index of the acceleration bias ``d_y`` (``d_z`` follows) in the augmented state.
BIAS = STATE_SIZE


def add_bias(x: Array, bias: Array, span: float) -> None:
    """``x`` (in place) plus what a constant acceleration ``bias = (d_y, d_z)`` adds over
    ``span`` seconds: ``p += d span²/2``, ``v += d span``."""
    for axis, (pos, vel) in enumerate(((State.Y, State.VY), (State.Z, State.VZ))):
        x[pos] += 0.5 * bias[axis] * span * span
        x[vel] += bias[axis] * span


def jacobian(x: Array, u1: float, plant: Array) -> Array:
    """``A = ∂f/∂x`` of the nominal dynamics at ``x`` with thrust ``u1`` (``len(x)`` × ``len(x)``:
    with the bias states, ``∂v̇/∂d = I``)."""
    n = len(x)
    a = np.zeros((n, n))
    if n > STATE_SIZE:
        a[State.VY, BIAS] = 1.0
        a[State.VZ, BIAS + 1] = 1.0
    m = plant[PlantParam.MASS]
    phi = x[State.PHI]
    a[State.Y, State.VY] = 1.0
    a[State.Z, State.VZ] = 1.0
    a[State.PHI, State.OMEGA] = 1.0
    a[State.VY, State.PHI] = -(u1 / m) * math.cos(phi)
    a[State.VZ, State.PHI] = -(u1 / m) * math.sin(phi)
    return a


class VehicleEstimator:
    """The EKF of the module docstring; ``x``/``p`` refer to tick ``stamp`` (``x[:6]`` the
    state; with ``sigma_disturbance``, ``x[6:8]`` the acceleration bias, prior
    ``N(0, sigma_disturbance0² I)``)."""

    def __init__(self, x0: Array, p0: Array, r: Array, dt: float, plant: Array,
                 sigma_accel: float, sigma_roll: float, sigma_disturbance: float | None = None,
                 sigma_disturbance0: float = 3.0) -> None:
        n = STATE_SIZE if sigma_disturbance is None else STATE_SIZE + 2
        self.x = np.zeros(n)
        self.x[:STATE_SIZE] = x0
        self.p = np.zeros((n, n))
        self.p[:STATE_SIZE, :STATE_SIZE] = p0
        self.r = r
        self.dt = dt
        self.plant = plant
        self.stamp = 0
        _f2, qa = white_acceleration(dt, sigma_accel)
        _, qr = white_acceleration(dt, sigma_roll)
        q = np.zeros((n, n))
        for (i, j), block in (((State.Y, State.VY), qa), ((State.Z, State.VZ), qa),
                              ((State.PHI, State.OMEGA), qr)):
            q[np.ix_([i, j], [i, j])] = block
        if sigma_disturbance is not None:
            for index in (BIAS, BIAS + 1):
                self.p[index, index] = sigma_disturbance0**2
                q[index, index] = sigma_disturbance**2 * dt
        self.q = q
        self.h = np.eye(STATE_SIZE, n)

    @property
    def bias(self) -> Array:
        """The estimated acceleration bias ``(d_y, d_z)`` (zeros without the bias states)."""
        return self.x[BIAS:BIAS + 2].copy() if len(self.x) > STATE_SIZE else np.zeros(2)

    def predict_to(self, stamp: int, inputs: Array) -> None:
        """Predict tick by tick up to ``stamp`` with the applied ``inputs`` (ticks × 2)."""
        dt = self.dt
        while self.stamp < stamp:
            u1, _u2 = inputs[self.stamp]
            a = jacobian(self.x, float(u1), self.plant)
            f = np.eye(len(self.x)) + a * dt + (a @ a) * (0.5 * dt * dt)
            _, self.p = predict(self.x, self.p, f, self.q)
            if len(self.x) > STATE_SIZE:
                state = self.x[:STATE_SIZE].copy()
                propagate(state, inputs, self.stamp, 1, dt, self.plant)
                add_bias(state, self.x[BIAS:], dt)
                self.x[:STATE_SIZE] = state
            else:
                propagate(self.x, inputs, self.stamp, 1, dt, self.plant)
            self.stamp += 1

    def correct(self, z: Array) -> None:
        """Fuse the measurement ``z`` of the state at ``stamp``."""
        self.x, self.p, _ = update(self.x, self.p, z, self.h, self.r)

    def nees(self, truth: Array) -> float:
        """``(x - x̂)ᵀ P⁻¹ (x - x̂)`` at ``stamp``."""
        e = truth[:STATE_SIZE] - self.x[:STATE_SIZE]
        return float(e @ np.linalg.solve(self.p[:STATE_SIZE, :STATE_SIZE], e))
