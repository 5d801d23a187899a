"""Buffers a layer reuses from step to step, and the one call into the QP layer."""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from quadcbf.qp import QP, QPStatus, solve
from quadcbf.qp.backends import solve_daqp_buffers

Array = NDArray[np.float64]
BIG = 1e30


class BarrierBuffers:
    """Rows ``G a >= c`` of every barrier, their ``h``, and which ones are in the QP."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.G = np.zeros((capacity, 2))
        self.c = np.zeros(capacity)
        self.h = np.zeros(capacity)
        self.keep = np.ones(capacity, dtype=np.bool_)
        self.count = 0

    def ensure(self, rows: int) -> BarrierBuffers:
        """These buffers, or bigger ones if ``rows`` do not fit."""
        return self if rows <= self.capacity else BarrierBuffers(max(rows, 2 * self.capacity))


class QPBuffers:
    """A DAQP-format QP of ``n`` variables and up to ``capacity`` rows."""

    def __init__(self, n: int, capacity: int) -> None:
        self.n = n
        self.capacity = capacity
        self.H = np.zeros((n, n))
        self.f = np.zeros(n)
        self.A = np.zeros((capacity, n))
        self.bu = np.zeros(n + capacity)
        self.bl = np.zeros(n + capacity)
        self.sense = np.zeros(n + capacity, dtype=np.int32)
        self.rows = np.zeros(capacity, dtype=np.int64)

    def ensure(self, rows: int) -> QPBuffers:
        """These buffers, or bigger ones if ``rows`` do not fit."""
        return self if rows <= self.capacity else QPBuffers(self.n, max(rows, 2 * self.capacity))

    def as_qp(self, m: int) -> QP:
        """The first ``m`` rows as a :class:`QP` (infinite bounds for DAQP's ±1e30)."""
        n = self.n

        def inf(x: Array) -> Array:
            y = x.copy()
            y[y >= BIG] = math.inf
            y[y <= -BIG] = -math.inf
            return y

        return QP(
            H=self.H.copy(),
            f=self.f.copy(),
            A=self.A[:m].copy(),
            lower=inf(self.bl[n : n + m]),
            upper=inf(self.bu[n : n + m]),
            lb=inf(self.bl[:n]),
            ub=inf(self.bu[:n]),
        )

    def solve(self, m: int, backend: str) -> tuple[Array, QPStatus, float, Array | None]:
        """Solve the first ``m`` rows; returns ``x``, the status, the solve time (s) and
        the multipliers of ``[bounds; rows]`` (``None`` when the backend gives none)."""
        if backend == "daqp":
            n = self.n
            start = time.perf_counter()
            x, status, lam = solve_daqp_buffers(
                self.H,
                self.f,
                self.A[:m],
                self.bu[: n + m],
                self.bl[: n + m],
                self.sense[: n + m],
            )
            return x, status, time.perf_counter() - start, lam
        result = solve(self.as_qp(m), backend)
        return result.x, result.status, result.solve_time, None
