"""The data of a QP and of its answer."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadcbf.kernels.layout import QPStatus

Array = NDArray[np.float64]

__all__ = ["QP", "QPResult", "QPStatus"]


@dataclass
class QP:
    """``min ½xᵀHx + fᵀx  s.t.  lb <= x <= ub,  lower <= Ax <= upper``.

    Infinite bounds mean no bound. ``H`` may be positive semidefinite (linear slack costs);
    a backend that needs a definite ``H`` regularises it and says so in its name.
    """

    H: Array
    f: Array
    A: Array
    lower: Array
    upper: Array
    lb: Array
    ub: Array

    @property
    def n(self) -> int:
        """Number of decision variables."""
        return int(self.f.shape[0])

    @property
    def m(self) -> int:
        """Number of general constraint rows."""
        return int(self.A.shape[0])

    def objective(self, x: Array) -> float:
        """``½xᵀHx + fᵀx``."""
        return float(0.5 * x @ self.H @ x + self.f @ x)

    def violation(self, x: Array) -> float:
        """Largest violation of any bound or row at ``x`` (0 when feasible)."""
        Ax = self.A @ x
        parts = [
            np.maximum(self.lb - x, 0.0),
            np.maximum(x - self.ub, 0.0),
            np.maximum(self.lower - Ax, 0.0),
            np.maximum(Ax - self.upper, 0.0),
        ]
        return float(max((float(p.max()) if p.size else 0.0) for p in parts))


@dataclass
class QPResult:
    """A backend's answer: ``x`` is only meaningful when ``status`` is OPTIMAL."""

    x: Array
    status: QPStatus
    objective: float
    solve_time: float
    backend: str
    code: int = 0
    message: str = ""
