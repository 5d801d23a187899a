"""What the position layer tracks: a set-point goal or a time-parameterised path.

The built-in references are evaluated by the compiled reference law
(:func:`quadcbf.kernels.motion.reference_state`) inside the control step; any other object
with ``goal`` and ``state(t)`` is asked by the controller at every step.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from quadcbf.controllers.params import ReferenceLaw
from quadcbf.errors import QuadcbfError
from quadcbf.kernels.layout import MEMORY_SIZE
from quadcbf.kernels.layout import PARAM_SIZE
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import ReferenceKind
from quadcbf.kernels.motion import reference_state

Array = NDArray[np.float64]
ReferenceState = tuple[Array, Array, Array]


class Reference(Protocol):
    """``p_ref(t), v_ref(t), a_ref(t)`` of the position CLF."""

    goal: Array

    def state(self, t: float) -> ReferenceState:
        """``(p_ref, v_ref, a_ref)`` at time ``t``."""
        ...


def _point(name: str, value: Array) -> Array:
    p = np.asarray(value, dtype=float)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise QuadcbfError(f"{name}: expected 2 finite coordinates, got {value!r}")
    return p


class BuiltinReference:
    """A reference the kernels evaluate (:attr:`law`)."""

    goal: Array
    law: ReferenceLaw

    def state(self, t: float) -> ReferenceState:
        """``(p_ref, v_ref, a_ref)`` at time ``t``, from the compiled reference law."""
        params = np.zeros(PARAM_SIZE)
        memory = np.zeros(MEMORY_SIZE)
        params[Param.REF_GOAL_Y], params[Param.REF_GOAL_Z] = self.law.goal
        kind = ReferenceKind.SETPOINT
        if self.law.start is not None:
            kind = ReferenceKind.LINE
            params[Param.REF_START_Y], params[Param.REF_START_Z] = self.law.start
            params[Param.REF_DELTA_Y] = self.law.goal[0] - self.law.start[0]
            params[Param.REF_DELTA_Z] = self.law.goal[1] - self.law.start[1]
            params[Param.REF_DURATION] = self.law.duration
        reference_state(float(t), params, int(kind), memory)
        p = memory[Memory.REF_PY : Memory.REF_PZ + 1].copy()
        v = memory[Memory.REF_VY : Memory.REF_VZ + 1].copy()
        a = memory[Memory.REF_AY : Memory.REF_AZ + 1].copy()
        return p, v, a


class SetPoint(BuiltinReference):
    """A fixed goal: ``p_ref = goal``, ``v_ref = a_ref = 0``."""

    def __init__(self, goal: Array) -> None:
        self.goal = _point("goal", goal)
        self.law = ReferenceLaw(goal=(float(self.goal[0]), float(self.goal[1])))


class StraightLine(BuiltinReference):
    """The segment from ``start`` to ``goal`` flown with a minimum-jerk time law.

    ``p_ref(t) = start + s(τ)(goal - start)``, ``τ = t/T``, ``s = 10τ³ - 15τ⁴ + 6τ⁵``,
    with ``T`` chosen so that the peak speed ``1.875 |goal - start| / T`` is ``speed``.
    """

    def __init__(self, start: Array, goal: Array, speed: float) -> None:
        self.start = _point("start", start)
        self.goal = _point("goal", goal)
        if not (np.isfinite(speed) and speed > 0):
            raise QuadcbfError(f"speed: must be finite and positive, got {speed}")
        self.delta = self.goal - self.start
        self.law = ReferenceLaw(
            goal=(float(self.goal[0]), float(self.goal[1])),
            start=(float(self.start[0]), float(self.start[1])),
            speed=float(speed),
        )
        self.duration = self.law.duration
