"""The attitude loop's lag as the position layer sees it (issue 8, ``lag_compensation``).

The position QP commands a virtual acceleration ``a``, but the vehicle realises it only
through its roll: the realised acceleration follows the command with a lag. Model that lag
by its **equivalent delay** ``τ`` (the first moment of the loop's impulse response, which is
the area between a unit step and the normalised step response,
``τ = ∫₀^∞ (1 - y(t)/y(∞)) dt``; a first-order lag ``1/(1 + τ s)`` and a dead time
``e^{-τ s}`` share it, and they agree to first order in ``s``). Under a dead time ``τ`` the
command of time ``t`` acts at ``t + τ``, and over ``[t, t + τ]`` the vehicle flies the
commands already given, which the prediction takes as the acceleration realised now,
``a_r = (u1/m) b(φ) - g e_z`` (:func:`realised`; the held command itself would feed the
last answer back into the next one):

    p̂ = p + v τ + ½ a_r τ²,    v̂ = v + a_r τ,

and every obstacle is predicted by its motion as the controller knows it (its table's
centre, velocity and acceleration): ``ô = o + ȯ τ + ½ ö τ²``, ``ô̇ = ȯ + ö τ``, ``ô̈ = ö``.
The position layer's barrier rows are those at ``(p̂, v̂)`` against ``ô``: then
``ḧ + β ḣ + α h >= 0`` holds for ``h`` of the predicted state, whose acceleration *is* the
command, so the HOCBF argument applies to ``h(x(t + τ))`` (a predictor, as for CBFs with
input delay). The attitude layer keeps the rows at the current state: its thrust acts at
once.

:func:`predict` writes the predicted state and table; :func:`equivalent_delay` reads ``τ``
off a sampled step response (the response itself: :mod:`quadcbf.kernels.response`).
"""

from __future__ import annotations

import math

from numba import njit

from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import State
from quadcbf.kernels.options import UNCOUNTED


@njit(**UNCOUNTED)
def realised(x, params, memory):  # type: ignore[no-untyped-def]
    """``a_r = (u1/m) b(φ) - g e_z``: the acceleration the vehicle realises now, with the
    last thrust command ``memory[U1]`` at the current roll (``b(φ) = (-sin φ, cos φ)``)."""
    per_mass = memory[Memory.U1] / params[Param.MASS]
    return (
        -per_mass * math.sin(x[State.PHI]),
        per_mass * math.cos(x[State.PHI]) - params[Param.GRAVITY],
    )


@njit(**UNCOUNTED)
def predict(x, obstacles, params, memory, x_out, table_out):  # type: ignore[no-untyped-def]
    """``x_out``: the state ``τ = params[LAG_TIME]`` ahead under the realised acceleration
    (:func:`realised`; roll and roll rate as they are); ``table_out``: every obstacle
    ``τ`` ahead under its own constant acceleration (module docstring)."""
    lead = params[Param.LAG_TIME]
    half = 0.5 * lead * lead
    ay, az = realised(x, params, memory)
    for i in range(x.shape[0]):
        x_out[i] = x[i]
    x_out[State.Y] = x[State.Y] + x[State.VY] * lead + ay * half
    x_out[State.Z] = x[State.Z] + x[State.VZ] * lead + az * half
    x_out[State.VY] = x[State.VY] + ay * lead
    x_out[State.VZ] = x[State.VZ] + az * lead
    for j in range(obstacles.shape[0]):
        for col in range(obstacles.shape[1]):
            table_out[j, col] = obstacles[j, col]
        oy = obstacles[j, Obstacle.ACCEL_Y]
        oz = obstacles[j, Obstacle.ACCEL_Z]
        table_out[j, Obstacle.CENTRE_Y] += obstacles[j, Obstacle.VELOCITY_Y] * lead + oy * half
        table_out[j, Obstacle.CENTRE_Z] += obstacles[j, Obstacle.VELOCITY_Z] * lead + oz * half
        table_out[j, Obstacle.VELOCITY_Y] += oy * lead
        table_out[j, Obstacle.VELOCITY_Z] += oz * lead


@njit(**UNCOUNTED)
def equivalent_delay(response, dt):  # type: ignore[no-untyped-def]
    """``τ = Σ_k (1 - y_k / y_final) dt``: the equivalent delay of a step response sampled
    every ``dt`` from the step on (``y_final``: its last sample, the settled value)."""
    final = response[response.shape[0] - 1]
    area = 0.0
    for k in range(response.shape[0]):
        area += (1.0 - response[k] / final) * dt
    return area
