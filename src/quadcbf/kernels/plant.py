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

import numpy as np
from numba import njit

from quadcbf.kernels.layout import STATE_SIZE, PlantParam, State


@njit(cache=True, error_model="numpy")
def derivative(x, u1, u2, plant, out):  # type: ignore[no-untyped-def]
    """``out = ẋ = f(x, u)``."""
    mass = plant[PlantParam.MASS]
    phi = x[State.PHI]
    out[State.Y] = x[State.VY]
    out[State.VY] = -(u1 / mass) * math.sin(phi)
    out[State.Z] = x[State.VZ]
    out[State.VZ] = -plant[PlantParam.GRAVITY] + (u1 / mass) * math.cos(phi)
    out[State.PHI] = x[State.OMEGA]
    out[State.OMEGA] = u2 / plant[PlantParam.INERTIA]


@njit(cache=True, error_model="numpy")
def integrate(x, u1, u2, step, substeps, plant):  # type: ignore[no-untyped-def]
    """Advance ``x`` in place by ``substeps`` classical Runge-Kutta steps of ``step`` s
    with ``u`` held: ``k1 = f(x)``, ``k2 = f(x + h/2 k1)``, ``k3 = f(x + h/2 k2)``,
    ``k4 = f(x + h k3)``, ``x⁺ = x + h/6 (k1 + 2k2 + 2k3 + k4)`` (local error ``O(h⁵)``)."""
    k1 = np.empty(STATE_SIZE)
    k2 = np.empty(STATE_SIZE)
    k3 = np.empty(STATE_SIZE)
    k4 = np.empty(STATE_SIZE)
    trial = np.empty(STATE_SIZE)
    half = 0.5 * step
    sixth = step / 6.0
    for _ in range(substeps):
        derivative(x, u1, u2, plant, k1)
        for i in range(STATE_SIZE):
            trial[i] = x[i] + half * k1[i]
        derivative(trial, u1, u2, plant, k2)
        for i in range(STATE_SIZE):
            trial[i] = x[i] + half * k2[i]
        derivative(trial, u1, u2, plant, k3)
        for i in range(STATE_SIZE):
            trial[i] = x[i] + step * k3[i]
        derivative(trial, u1, u2, plant, k4)
        for i in range(STATE_SIZE):
            x[i] = x[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, error_model="numpy")
def rotor_forces(u1, u2, plant):  # type: ignore[no-untyped-def]
    """``(F_l, F_r) = ((u1 - u2/l)/2, (u1 + u2/l)/2)``."""
    difference = u2 / plant[PlantParam.ARM]
    return 0.5 * (u1 - difference), 0.5 * (u1 + difference)


@njit(cache=True, error_model="numpy")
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
