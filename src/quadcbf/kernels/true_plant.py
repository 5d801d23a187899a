"""The true plant (issue 9): :mod:`quadcbf.kernels.plant`'s rigid body with model mismatch.

State ``x = [y, ẏ, z, ż, φ, φ̇, F_l, F_r]`` (:class:`~quadcbf.kernels.layout.TrueState`).
The rigid body is :func:`quadcbf.kernels.plant.derivative` (the maths once) with the true
mass and inertia in its ``plant`` array, driven by the rotor forces; on top of it:

- rotor lag (``τ = mismatch[MOTOR_TIME_CONSTANT] > 0``): ``Ḟ_i = (F_cmd,i - F_i)/τ`` with the
  commanded forces held over the tick; the thrust and moment come from the state's forces,
  ``u1 = F_l + F_r``, ``u2 = l (F_r - F_l)``. With ``τ = 0`` the commanded input acts at
  once and ``F`` is set to the commanded forces (no dynamics);
- linear drag against the air: ``m v̇ += -c (v - w)``, ``w = (w_y, w_z)`` the air velocity
  (wind plus gust, held over the tick).

With no mismatch (``τ = 0``, ``c = 0``) :func:`integrate` performs exactly
:func:`quadcbf.kernels.plant.integrate`'s arithmetic (bit for bit: tested).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import TRUE_STATE_SIZE
from quadcbf.kernels.layout import Mismatch
from quadcbf.kernels.layout import PlantParam
from quadcbf.kernels.layout import TrueState
from quadcbf.kernels.options import COUNTED
from quadcbf.kernels.plant import derivative as rigid_derivative
from quadcbf.kernels.plant import integrate as rigid_integrate
from quadcbf.kernels.plant import rotor_forces


@njit(**COUNTED)
def derivative(x, f_left_cmd, f_right_cmd, plant, mismatch, out):  # type: ignore[no-untyped-def]
    """``out = ẋ`` of the lagged-rotor plant with drag (``τ > 0``)."""
    tau = mismatch[Mismatch.MOTOR_TIME_CONSTANT]
    f_left = x[TrueState.F_LEFT]
    f_right = x[TrueState.F_RIGHT]
    u1 = f_left + f_right
    u2 = plant[PlantParam.ARM] * (f_right - f_left)
    rigid_derivative(x, u1, u2, plant, out)
    _drag(x, plant, mismatch, out)
    out[TrueState.F_LEFT] = (f_left_cmd - f_left) / tau
    out[TrueState.F_RIGHT] = (f_right_cmd - f_right) / tau


@njit(**COUNTED)
def _drag(x, plant, mismatch, out):  # type: ignore[no-untyped-def]
    c = mismatch[Mismatch.DRAG]
    if c != 0.0:
        k = c / plant[PlantParam.MASS]
        out[TrueState.VY] -= k * (x[TrueState.VY] - mismatch[Mismatch.WIND_Y])
        out[TrueState.VZ] -= k * (x[TrueState.VZ] - mismatch[Mismatch.WIND_Z])


@njit(**COUNTED)
def _rigid_with_drag(x, u1, u2, plant, mismatch, out):  # type: ignore[no-untyped-def]
    rigid_derivative(x, u1, u2, plant, out)
    _drag(x, plant, mismatch, out)


@njit(**COUNTED)
def integrate(x, u1, u2, step, substeps, plant, mismatch):  # type: ignore[no-untyped-def]
    """Advance the true state ``x`` in place by ``substeps`` RK4 steps of ``step`` s, the
    commanded (already saturated) ``u`` held."""
    f_left_cmd, f_right_cmd = rotor_forces(u1, u2, plant)
    tau = mismatch[Mismatch.MOTOR_TIME_CONSTANT]
    if tau <= 0.0:
        x[TrueState.F_LEFT] = f_left_cmd
        x[TrueState.F_RIGHT] = f_right_cmd
        if mismatch[Mismatch.DRAG] == 0.0:
            rigid_integrate(x[:STATE_SIZE], u1, u2, step, substeps, plant)
            return
    n = TRUE_STATE_SIZE
    stage_rates = np.empty((4, n))  # the stages' k1 … k4
    trial = x.copy()
    half = 0.5 * step
    sixth = step / 6.0
    for _ in range(substeps):
        for i in range(n):
            trial[i] = x[i]
        for stage in range(4):  # k1 = f(x), k2 = f(x + h/2 k1), k3 = f(x + h/2 k2), k4
            _eval(trial, u1, u2, f_left_cmd, f_right_cmd, tau, plant, mismatch, stage_rates[stage])
            if stage < 3:
                weight = half if stage < 2 else step
                for i in range(n):
                    trial[i] = x[i] + weight * stage_rates[stage, i]
        for i in range(n):
            x[i] = x[i] + sixth * (stage_rates[0, i] + 2.0 * stage_rates[1, i]
                                   + 2.0 * stage_rates[2, i] + stage_rates[3, i])


@njit(**COUNTED)
def _eval(x, u1, u2, f_left_cmd, f_right_cmd, tau, plant, mismatch, out):  # type: ignore[no-untyped-def]
    if tau > 0.0:
        derivative(x, f_left_cmd, f_right_cmd, plant, mismatch, out)
    else:
        _rigid_with_drag(x, u1, u2, plant, mismatch, out)
        out[TrueState.F_LEFT] = 0.0
        out[TrueState.F_RIGHT] = 0.0
