"""The planar quadrotor (paper §II-A): dynamics, rotor limits and the integrator.

State ``x = [y, ẏ, z, ż, φ, φ̇]`` (:class:`~quadcbf.kernels.layout.State`), inputs ``u1``
(total thrust, N) and ``u2`` (roll moment, N·m):

    ÿ = -(u1/m) sin φ      z̈ = -g + (u1/m) cos φ      φ̈ = u2 / Ixx

made by two rotors, ``u1 = F_l + F_r``, ``u2 = l (F_r - F_l)``, each ``0 <= F <= F_max``.
The plant's parameters (:class:`~quadcbf.kernels.layout.PlantParam`) are its own array:
the truth, which the controller's model copies but need not equal.
"""

from __future__ import annotations

import math

from numba import njit

from quadcbf.kernels.finite import all_finite
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import PlantParam
from quadcbf.kernels.layout import State
from quadcbf.kernels.options import UNCOUNTED


@njit(cache=True, error_model="numpy", inline="always")
def finite_state(x):  # type: ignore[no-untyped-def]
    """Whether every entry of the state is finite."""
    return all_finite(x[:STATE_SIZE])


@njit(**UNCOUNTED)
def rates(vy, vz, phi, omega, u1, u2, plant):  # type: ignore[no-untyped-def]
    """``ẋ = f(x, u)`` as a tuple in :class:`~quadcbf.kernels.layout.State` order (it
    needs only the velocities and the roll of ``x``)."""
    mass = plant[PlantParam.MASS]
    return (
        vy,
        -(u1 / mass) * math.sin(phi),
        vz,
        -plant[PlantParam.GRAVITY] + (u1 / mass) * math.cos(phi),
        omega,
        u2 / plant[PlantParam.INERTIA],
    )


@njit(**UNCOUNTED)
def derivative(x, u1, u2, plant, out):  # type: ignore[no-untyped-def]
    """``out = ẋ = f(x, u)``."""
    d = rates(x[State.VY], x[State.VZ], x[State.PHI], x[State.OMEGA], u1, u2, plant)
    for i in range(STATE_SIZE):
        out[i] = d[i]


@njit(**UNCOUNTED)
def _stage(x, k, h, u1, u2, plant):  # type: ignore[no-untyped-def]
    """``f(x + h k)`` (the trial state of an RK4 stage, without storing it); ``k`` is a
    :func:`rates` tuple (a tuple takes no enum index: 1, 3, 4, 5 are ``State.VY``, ``VZ``,
    ``PHI``, ``OMEGA``)."""
    return rates(
        x[State.VY] + h * k[1],
        x[State.VZ] + h * k[3],
        x[State.PHI] + h * k[4],
        x[State.OMEGA] + h * k[5],
        u1,
        u2,
        plant,
    )


@njit(**UNCOUNTED)
def integrate(x, u1, u2, step, substeps, plant):  # type: ignore[no-untyped-def]
    """Advance ``x`` in place by ``substeps`` classical Runge-Kutta steps of ``step`` s
    with ``u`` held: ``k1 = f(x)``, ``k2 = f(x + h/2 k1)``, ``k3 = f(x + h/2 k2)``,
    ``k4 = f(x + h k3)``, ``x⁺ = x + h/6 (k1 + 2k2 + 2k3 + k4)`` (local error ``O(h⁵)``).
    The stages live in registers: no allocation."""
    half = 0.5 * step
    sixth = step / 6.0
    for _ in range(substeps):
        k1 = rates(x[State.VY], x[State.VZ], x[State.PHI], x[State.OMEGA], u1, u2, plant)
        k2 = _stage(x, k1, half, u1, u2, plant)
        k3 = _stage(x, k2, half, u1, u2, plant)
        k4 = _stage(x, k3, step, u1, u2, plant)
        for i in range(STATE_SIZE):
            x[i] = x[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(**UNCOUNTED)
def rotor_forces(u1, u2, plant):  # type: ignore[no-untyped-def]
    """``(F_l, F_r) = ((u1 - u2/l)/2, (u1 + u2/l)/2)``."""
    difference = u2 / plant[PlantParam.ARM]
    return 0.5 * (u1 - difference), 0.5 * (u1 + difference)


@njit(**UNCOUNTED)
def saturate(u1, u2, plant):  # type: ignore[no-untyped-def]
    """``(u1, u2, clipped)``: each rotor force clipped to ``[0, F_max]``; ``clipped`` when a
    force moved by more than ``1e-9 m g`` (an actuator saturation, counted in the log)."""
    f_max = plant[PlantParam.ROTOR_FORCE_MAX]
    left, right = rotor_forces(u1, u2, plant)
    left_applied = min(max(left, 0.0), f_max)
    right_applied = min(max(right, 0.0), f_max)
    excess = max(abs(left_applied - left), abs(right_applied - right))
    if excess <= 1e-9 * plant[PlantParam.MASS] * plant[PlantParam.GRAVITY]:
        return u1, u2, False
    return (
        left_applied + right_applied,
        plant[PlantParam.ARM] * (right_applied - left_applied),
        True,
    )
