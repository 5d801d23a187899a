"""What the position layer tracks: a set-point goal or a time-parameterised path."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
ReferenceState = tuple[Array, Array, Array]


class Reference(Protocol):
    """``p_ref(t), v_ref(t), a_ref(t)`` of the position CLF."""

    goal: Array

    def state(self, t: float) -> ReferenceState:
        """``(p_ref, v_ref, a_ref)`` at time ``t``."""
        ...


class SetPoint:
    """A fixed goal: ``p_ref = goal``, ``v_ref = a_ref = 0``."""

    def __init__(self, goal: Array) -> None:
        self.goal = np.asarray(goal, dtype=float)

    def state(self, t: float) -> ReferenceState:
        z = np.zeros(2)
        return self.goal, z, z


class StraightLine:
    """The segment from ``start`` to ``goal`` flown with a minimum-jerk time law.

    ``p_ref(t) = start + s(τ)(goal - start)``, ``τ = t/T``, ``s = 10τ³ - 15τ⁴ + 6τ⁵``,
    with ``T`` chosen so that the peak speed ``1.875 |goal - start| / T`` is ``speed``.
    """

    def __init__(self, start: Array, goal: Array, speed: float) -> None:
        self.start = np.asarray(start, dtype=float)
        self.goal = np.asarray(goal, dtype=float)
        self.delta = self.goal - self.start
        dist = float(np.linalg.norm(self.delta))
        self.duration = max(1.875 * dist / speed, 1e-9)

    def state(self, t: float) -> ReferenceState:
        T = self.duration
        tau = min(max(t / T, 0.0), 1.0)
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        if t >= T or t <= 0:
            ds = dds = 0.0
        else:
            ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T
            dds = (60 * tau - 180 * tau**2 + 120 * tau**3) / T**2
        return self.start + s * self.delta, ds * self.delta, dds * self.delta
