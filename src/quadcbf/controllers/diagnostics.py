"""What each control layer reports about its step."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from quadcbf.qp import QPStatus

Array = NDArray[np.float64]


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
    were active at the answer, the Lyapunov value and the solve time (s).

    ``active`` names the active constraints (``clf``, ``obstacle[j]``, ``wall[i]``, ``tilt``,
    ``thrust``), decoded on demand from the solve's multipliers into ``active_codes``
    (``CLF``, ``TILT``, ``THRUST`` or a barrier row number: obstacles first, then the four
    walls); ``rows_in_qp`` and
    ``rows_total`` count the barrier rows that constraint selection let into the QP and the
    rows there were.
    """

    status: QPStatus = QPStatus.OPTIMAL
    fallback: Fallback = Fallback.NONE
    clf_slack: float = 0.0
    cbf_slack: float = 0.0
    V: float = 0.0
    solve_time: float = 0.0
    n_obstacles: int = 0
    x: Array | None = None
    duals: Array | None = None
    row_map: NDArray[np.int64] | None = None
    tilt_h: float = float("nan")
    rows_in_qp: int = 0
    rows_total: int = 0
    resolves: int = 0

    @property
    def active_codes(self) -> tuple[int, ...]:
        """Codes of the active constraints, from the multipliers of the solve (position
        layer only; empty where the layer fell back to its emergency command)."""
        if self._codes is None:
            self._codes = _decode(self.x, self.duals, self.row_map)
        return self._codes

    _codes: tuple[int, ...] | None = None

    @property
    def active(self) -> tuple[str, ...]:
        """Names of the constraints active at the layer's answer."""
        names = []
        for code in self.active_codes:
            if code == CLF:
                names.append("clf")
            elif code == TILT:
                names.append("tilt")
            elif code == THRUST:
                names.append("thrust")
            elif code < self.n_obstacles:
                names.append(f"obstacle[{code}]")
            else:
                names.append(f"wall[{code - self.n_obstacles}]")
        return tuple(names)


CLF, TILT, THRUST = -1, -2, -3


def _decode(
    x: Array | None, duals: Array | None, row_map: NDArray[np.int64] | None
) -> tuple[int, ...]:
    """Position-layer QP rows are ``[CLF, barrier rows (row_map), tilt+, tilt-]`` after
    the ``n`` simple bounds; an active row has a non-zero multiplier."""
    if x is None or duals is None or row_map is None:
        return ()
    n = x.shape[0]
    rows = duals[n:]
    m = rows.shape[0]
    codes: list[int] = []
    for i in np.flatnonzero(rows):
        if i == 0:
            codes.append(CLF)
        elif i >= m - 2:
            if TILT not in codes:
                codes.append(TILT)
        else:
            codes.append(int(row_map[i - 1]))
    if duals[1] != 0.0:
        codes.append(THRUST)
    return tuple(codes)
