"""The attitude loop's step response, flown by the kernels' own control step (issue 8).

From hover (``x = 0``, the held command ``a = 0`` settled), the held virtual acceleration
steps to ``(a_y, 0)``; every attitude period the control step runs its attitude layer only
(``StepPart.ATTITUDE``: the mapping and the attitude QP, no position update, no obstacles,
no walls), the rotors are saturated and the plant integrated, exactly as in a flight. The
realised lateral acceleration ``-(u1/m) sin φ`` of each period, divided by ``a_y``, is the
response whose equivalent delay (:func:`quadcbf.kernels.lag.equivalent_delay`) the lag
compensation uses.
"""

from __future__ import annotations

import math

from numba import njit

from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import State
from quadcbf.kernels.layout import StepPart
from quadcbf.kernels.plant import integrate
from quadcbf.kernels.plant import saturate
from quadcbf.kernels.step import control_step


@njit(cache=True, error_model="numpy")
def step_response(  # type: ignore[no-untyped-def]
    params, flags, plant, accel_y, dt, substeps, memory, scratch_f, scratch_i, obstacles, x, out
):
    """``out[k]``: the realised ``a_y / accel_y`` over attitude period ``k`` after the step
    (module docstring); ``flags`` is a copy the caller lets this function edit (walls and
    timing off), ``x`` the start state (hover), ``obstacles`` an empty table."""
    flags[Flag.WALLS] = 0
    flags[Flag.TIMING] = 0
    memory[:] = 0.0
    memory[Memory.LAST_TIME] = -math.inf
    memory[Memory.ACCEL_GUESS] = params[Param.ACCEL_BOUND]
    memory[Memory.STEP_PART] = StepPart.ATTITUDE.value
    memory[Memory.ACCEL_Y] = accel_y
    memory[Memory.ACCEL_Z] = 0.0
    mass = params[Param.MASS]
    for k in range(out.shape[0]):
        control_step(k * dt, x, obstacles, params, flags, memory, scratch_f, scratch_i)
        u1, u2, _ = saturate(memory[Memory.U1], memory[Memory.U2], plant)
        out[k] = -(u1 / mass) * math.sin(x[State.PHI]) / accel_y
        integrate(x, u1, u2, dt / substeps, substeps, plant)
