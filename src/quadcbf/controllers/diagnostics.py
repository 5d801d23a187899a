"""What each control layer reports about its step, read from the controller's memory
(:class:`~quadcbf.kernels.layout.Memory`) and the row-layout descriptor."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadcbf.kernels.layout import Fallback
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import RowKind
from quadcbf.qp import QPStatus

Array = NDArray[np.float64]

__all__ = ["Fallback", "LayerDiagnostics", "attitude_diagnostics", "position_diagnostics"]


@dataclass(frozen=True)
class LayerDiagnostics:
    """One layer's step: QP status of the first solve, fallback taken, slacks, the Lyapunov
    value, the solve time (s), the constraints active at the answer (position layer:
    ``clf``, ``obstacle[j]``, ``wall[i]``, ``tilt``, ``thrust``), how many barrier rows
    constraint selection let into the QP of how many there were, and the re-solves."""

    status: QPStatus = QPStatus.OPTIMAL
    fallback: Fallback = Fallback.NONE
    clf_slack: float = 0.0
    cbf_slack: float = 0.0
    V: float = 0.0
    solve_time: float = 0.0
    tilt_h: float = float("nan")
    rows_in_qp: int = 0
    rows_total: int = 0
    resolves: int = 0
    active: tuple[str, ...] = ()

    @property
    def active_codes(self) -> tuple[str, ...]:
        """The active constraints (an alias of :attr:`active`)."""
        return self.active


def active_names(kinds: NDArray[np.int64], indices: NDArray[np.int64]) -> tuple[str, ...]:
    """Names of the active constraints recorded by the position layer."""
    names = []
    for kind, index in zip(kinds.tolist(), indices.tolist(), strict=True):
        if kind == RowKind.CLF:
            names.append("clf")
        elif kind == RowKind.TILT:
            names.append("tilt")
        elif kind == RowKind.THRUST:
            names.append("thrust")
        elif kind == RowKind.OBSTACLE:
            names.append(f"obstacle[{index}]")
        else:
            names.append(f"wall[{index}]")
    return tuple(names)


def position_diagnostics(memory: Array, active: tuple[str, ...]) -> LayerDiagnostics:
    """The position layer's diagnostics (held between its updates)."""
    return LayerDiagnostics(
        status=QPStatus(int(memory[Memory.POS_STATUS])),
        fallback=Fallback(int(memory[Memory.POS_FALLBACK])),
        clf_slack=float(memory[Memory.POS_CLF_SLACK]),
        cbf_slack=float(memory[Memory.POS_CBF_SLACK]),
        V=float(memory[Memory.POS_V]),
        solve_time=float(memory[Memory.POS_SOLVE_TIME]),
        rows_in_qp=int(memory[Memory.POS_ROWS_IN_QP]),
        rows_total=int(memory[Memory.ROW_COUNT]),
        resolves=int(memory[Memory.POS_RESOLVES]),
        active=active,
    )


def attitude_diagnostics(memory: Array) -> LayerDiagnostics:
    """The attitude layer's diagnostics of this step."""
    return LayerDiagnostics(
        status=QPStatus(int(memory[Memory.ATT_STATUS])),
        fallback=Fallback(int(memory[Memory.ATT_FALLBACK])),
        clf_slack=float(memory[Memory.ATT_CLF_SLACK]),
        cbf_slack=float(memory[Memory.ATT_CBF_SLACK]),
        V=float(memory[Memory.ATT_V]),
        solve_time=float(memory[Memory.ATT_SOLVE_TIME]),
        tilt_h=float(memory[Memory.ATT_TILT_H]),
        rows_in_qp=int(memory[Memory.ATT_ROWS_IN_QP]),
        rows_total=int(memory[Memory.ROW_COUNT]),
        resolves=int(memory[Memory.ATT_RESOLVES]),
    )
