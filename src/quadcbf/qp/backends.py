"""QP backends: the compiled exact solver, DAQP and quadprog through their native APIs, and
any solver that qpsolvers knows.

Each backend solves a :class:`QP` (:func:`solve`) and, for the controllers, the QP held in a
controller's buffers (:func:`buffer_solver`: a diagonal Hessian ``hess[:n]``, ``cost[:n]``,
``A[:m, :n]``, ``lower[:m] <= A x <= upper[:m]``, ``lb[:n] <= x <= ub[:n]``), returning the
answer, the status and the multipliers of ``[bounds; rows]`` (``None`` when the backend
gives none).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from quadcbf.errors import QuadcbfError
from quadcbf.qp import compiled
from quadcbf.qp.problem import QP
from quadcbf.qp.problem import QPResult
from quadcbf.qp.problem import QPStatus

Backend = Callable[[QP], QPResult]

_INF = 1e30  # what DAQP takes as "no bound"

try:
    from daqp import solve as _daqp_solve
except ImportError:  # pragma: no cover - daqp is a dependency
    _daqp_solve = None


def _exact(qp: QP) -> QPResult:
    """The compiled exact dual active-set solver (:mod:`quadcbf.qp.compiled`)."""
    return compiled.solve(qp)


def _daqp(qp: QP) -> QPResult:
    """DAQP, a dual active-set solver for small dense QPs; a semidefinite ``H`` is handled
    by its automatic proximal-point iterations (``eps_prox = -1``)."""
    import daqp

    upper = np.concatenate([np.minimum(qp.ub, _INF), np.minimum(qp.upper, _INF)])
    lower = np.concatenate([np.maximum(qp.lb, -_INF), np.maximum(qp.lower, -_INF)])
    sense = np.zeros(upper.shape[0], dtype=np.int32)
    start = time.perf_counter()
    # eps_prox < 0: DAQP regularises by itself only when H is singular (linear slack costs)
    H = np.ascontiguousarray(qp.H, dtype=float)
    f = np.ascontiguousarray(qp.f, dtype=float)
    A = np.ascontiguousarray(qp.A, dtype=float)
    x, _fval, flag, _info = daqp.solve(H, f, A, upper, lower, sense, eps_prox=-1)
    elapsed = time.perf_counter() - start
    if flag in (1, 2):
        status = QPStatus.OPTIMAL
    elif flag == -1:
        status = QPStatus.INFEASIBLE
    else:
        status = QPStatus.FAILED
    x = np.asarray(x, dtype=float)
    # DAQP's own fval is inexact after proximal iterations: report the objective at x
    return QPResult(x, status, qp.objective(x), elapsed, "daqp", int(flag))


QUADPROG_REGULARISATION = 1e-9


def _quadprog(qp: QP) -> QPResult:
    """quadprog (Goldfarb-Idnani); it needs a definite ``H``, so zero diagonal entries
    (linear slack costs) get ``QUADPROG_REGULARISATION`` added."""
    import quadprog

    H = qp.H.copy()
    d = np.diag(H).copy()
    d[d <= 0.0] = QUADPROG_REGULARISATION
    np.fill_diagonal(H, np.maximum(np.diag(H), d))
    rows = []
    rhs = []
    eye = np.eye(qp.n)
    for M, lo, hi in ((eye, qp.lb, qp.ub), (qp.A, qp.lower, qp.upper)):
        for i in range(M.shape[0]):
            if np.isfinite(lo[i]) and lo[i] > -_INF:
                rows.append(M[i])
                rhs.append(lo[i])
            if np.isfinite(hi[i]) and hi[i] < _INF:
                rows.append(-M[i])
                rhs.append(-hi[i])
    C = np.array(rows).T if rows else np.zeros((qp.n, 0))
    b = np.array(rhs) if rhs else np.zeros(0)
    start = time.perf_counter()
    try:
        x, _f, *_ = quadprog.solve_qp(H, -qp.f, C, b, 0)
    except ValueError as exc:
        elapsed = time.perf_counter() - start
        msg = str(exc)
        status = QPStatus.INFEASIBLE if "inconsistent" in msg else QPStatus.FAILED
        return QPResult(np.full(qp.n, np.nan), status, np.nan, elapsed, "quadprog", -1, msg)
    elapsed = time.perf_counter() - start
    x = np.asarray(x, dtype=float)
    return QPResult(x, QPStatus.OPTIMAL, qp.objective(x), elapsed, "quadprog", 0)


def _qpsolvers(name: str) -> Backend:
    def run(qp: QP) -> QPResult:
        import qpsolvers

        G_rows, h_rows = [], []
        for i in range(qp.m):
            if np.isfinite(qp.upper[i]):
                G_rows.append(qp.A[i])
                h_rows.append(qp.upper[i])
            if np.isfinite(qp.lower[i]):
                G_rows.append(-qp.A[i])
                h_rows.append(-qp.lower[i])
        G = np.array(G_rows) if G_rows else None
        h = np.array(h_rows) if h_rows else None
        lb = np.where(np.isfinite(qp.lb), qp.lb, -np.inf)
        ub = np.where(np.isfinite(qp.ub), qp.ub, np.inf)
        problem = qpsolvers.Problem(qp.H, qp.f, G, h, lb=lb, ub=ub)
        start = time.perf_counter()
        try:
            solution = qpsolvers.solve_problem(problem, solver=name)
        except Exception as exc:  # a backend's own error is a failed solve, reported
            return QPResult(
                np.full(qp.n, np.nan),
                QPStatus.FAILED,
                np.nan,
                time.perf_counter() - start,
                f"qpsolvers:{name}",
                -1,
                str(exc),
            )
        elapsed = time.perf_counter() - start
        if solution.found and solution.x is not None:
            x = np.asarray(solution.x, dtype=float)
            return QPResult(x, QPStatus.OPTIMAL, qp.objective(x), elapsed, f"qpsolvers:{name}")
        # a solve that found nothing is INFEASIBLE only when the solver certifies it
        # (the status some backends leave in ``extras``); otherwise it FAILED
        status_text = str(getattr(solution, "extras", {}).get("status", ""))
        certified = "infeasible" in status_text.lower() and "almost" not in status_text.lower()
        return QPResult(
            np.full(qp.n, np.nan),
            QPStatus.INFEASIBLE if certified else QPStatus.FAILED,
            np.nan,
            elapsed,
            f"qpsolvers:{name}",
            -1,
            status_text or "no solution found",
        )

    return run


_NATIVE: dict[str, Backend] = {compiled.NAME: _exact, "daqp": _daqp, "quadprog": _quadprog}


def get_backend(name: str) -> Backend:
    """The backend called ``name``: ``goldfarb-idnani``, ``daqp``, ``quadprog`` or
    ``qpsolvers:SOLVER``; raises :class:`QuadcbfError` naming the field ``solver``."""
    if name in _NATIVE:
        return _NATIVE[name]
    if name.startswith("qpsolvers:"):
        solver = name.split(":", 1)[1]
        try:
            import qpsolvers
        except ImportError as exc:
            raise QuadcbfError(f"solver: '{name}' needs the qpsolvers package") from exc
        if solver not in qpsolvers.available_solvers:
            raise QuadcbfError(
                f"solver: qpsolvers has no solver '{solver}' installed "
                f"(available: {', '.join(sorted(qpsolvers.available_solvers))})"
            )
        return _qpsolvers(solver)
    raise QuadcbfError(
        f"solver: unknown QP backend '{name}' (use one of {', '.join(available_backends())})"
    )


def available_backends() -> list[str]:
    """Names of the backends that can be used on this machine."""
    names = list(_NATIVE)
    try:
        import qpsolvers

        names += [f"qpsolvers:{s}" for s in sorted(qpsolvers.available_solvers)]
    except ImportError:
        pass
    return names


def solve(qp: QP, backend: str = "daqp") -> QPResult:
    """Solve ``qp`` with the named backend; never raises for an infeasible or failed solve.

    Crossed bounds (``lower > upper`` or ``lb > ub``) are infeasible whatever the backend
    would say (DAQP, for one, would report a row with crossed bounds solved)."""
    run = get_backend(backend)
    if np.any(qp.lower > qp.upper) or np.any(qp.lb > qp.ub):
        return QPResult(
            np.full(qp.n, np.nan), QPStatus.INFEASIBLE, np.nan, 0.0, backend, -1, "crossed bounds"
        )
    return run(qp)


BufferSolve = Callable[..., tuple[np.ndarray, QPStatus, "np.ndarray | None"]]


def buffer_solver(name: str) -> BufferSolve:
    """``solve(hess, cost, A, lower, upper, lb, ub, n, m) -> (x, status, multipliers)`` for
    the QP in a controller's buffers (module docstring), with backend ``name``."""
    get_backend(name)
    if name == "daqp":
        return _daqp_buffers

    def solve_held(*buffers: Any) -> tuple[np.ndarray, QPStatus, np.ndarray | None]:
        """``buffers = (hess, cost, A, lower, upper, lb, ub, n, m)``."""
        hess, cost, A, lower, upper, lb, ub, n, m = buffers
        qp = QP(np.diag(hess[:n]), cost[:n].copy(), A[:m, :n].copy(), lower[:m].copy(),
                upper[:m].copy(), lb[:n].copy(), ub[:n].copy())
        result = solve(qp, name)
        return result.x, result.status, None

    return solve_held


def _daqp_buffers(
    hess: np.ndarray,
    cost: np.ndarray,
    A: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    n: int,
    m: int,
) -> tuple[np.ndarray, QPStatus, np.ndarray | None]:
    """DAQP on a controller's buffers (the ``daqp`` backend's settings), with multipliers."""
    H = np.diag(hess[:n])
    upper_all = np.minimum(np.concatenate([ub[:n], upper[:m]]), _INF)
    lower_all = np.maximum(np.concatenate([lb[:n], lower[:m]]), -_INF)
    sense = np.zeros(n + m, dtype=np.int32)
    rows = np.ascontiguousarray(A[:m, :n])
    x, _fval, flag, info = _daqp_solve(
        H, cost[:n].copy(), rows, upper_all, lower_all, sense, eps_prox=-1
    )
    if flag in (1, 2):
        return x, QPStatus.OPTIMAL, info["lam"]
    return x, QPStatus.INFEASIBLE if flag == -1 else QPStatus.FAILED, info["lam"]
