"""What each control layer reports about its step."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from quadcbf.qp import QPStatus


class Fallback(IntEnum):
    """How a layer produced its command.

    ``NONE``: the configured QP was solved. ``RELAXED``: it was infeasible or failed, and the
    same QP with every barrier row softened by a slack of weight ``fallback_cbf_weight`` was
    solved instead (the barrier slack is logged). ``EMERGENCY``: that failed too and the layer
    returned its documented safe command (position: brake, ``a = -k v`` within the tilt
    limits; attitude: a roll PD law at ``u1d``, saturated to the rotor limits).
    """

    NONE = 0
    RELAXED = 1
    EMERGENCY = 2


@dataclass
class LayerDiagnostics:
    """One layer's step: QP status of the first solve, fallback taken, slacks, the rows that
    were active at the answer, the Lyapunov value and the solve time (s)."""

    status: QPStatus = QPStatus.OPTIMAL
    fallback: Fallback = Fallback.NONE
    clf_slack: float = 0.0
    cbf_slack: float = 0.0
    V: float = 0.0
    solve_time: float = 0.0
    active: tuple[str, ...] = ()
    tilt_h: float = float("nan")
