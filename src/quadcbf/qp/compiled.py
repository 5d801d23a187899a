"""An exact solver for the small dense QPs of the two control layers, compiled with numba.

Problem (the form of :class:`quadcbf.qp.QP`, with a *diagonal* Hessian)::

    minimise ½ xᵀ diag(hess) x + fᵀx   s.t.   lb <= x <= ub,   lower <= A x <= upper,

``n`` (3 or 4 here, at most :data:`N_MAX`) variables, ``m`` rows. ``hess >= 0``: a zero entry is
a slack with a linear cost (``h_i = 0``, ``f_i > 0``, ``lb_i = 0``), which makes the
Hessian only semidefinite. Bounds of magnitude ``>= 1e30`` (or infinite) are absent, as in
DAQP.

Method
------
1. **Semi-proximal outer iterations** (what DAQP does for a semidefinite diagonal ``H``):
   each zero diagonal entry gets a weight ``ε`` and its linear cost is shifted by
   ``-ε x̄_i`` around the previous iterate ``x̄`` (initially 0). Each inner problem is
   strictly convex, and the fixed point ``x = x̄`` solves the original problem.
2. **Inner solver**: the dual active-set method of Goldfarb and Idnani (1983) for a
   strictly convex QP, with the factorisation ``J = L⁻ᵀQ``, ``Qᵀ L⁻¹ N_A = [R; 0]`` of the
   active normals ``N_A`` kept up to date by Givens rotations (``G = LLᵀ``, here
   ``L = diag(√g)``). It adds the most violated constraint, measured in the metric of the
   Hessian (violation ``/ |N L⁻ᵀ|``, DAQP's normalised slack), and drops the active one
   whose multiplier reaches zero first. Infeasibility is proved when a violated
   constraint depends linearly on the active ones and no multiplier can be reduced (the
   dual is unbounded).
3. **Exact polish**: the working set ``W`` of the inner solution identifies the answer. The
   KKT system of the *unregularised* problem on ``W``,
   ``diag(hess) x + f = N_Wᵀλ``, ``N_W x = b_W``, on ``W`` sorted by constraint number, is
   solved by the Schur complement of ``W``'s rows when every slack is held at a bound by
   ``W`` (:func:`_reduced_kkt`), else by Gaussian elimination with partial pivoting
   (:func:`_full_kkt`). If it is regular, ``λ >= 0`` and ``x`` satisfies every constraint (to
   ``1e-9`` of the constraint's scale, or the primal tolerance), ``x`` is the optimum (the
   KKT conditions of a convex QP hold) and is returned. Otherwise the outer iteration
   continues from the inner solution; it also stops when ``‖x - x̄‖∞`` stagnates below
   ``1e-13`` of the scale.

The answer is thus the solution of a linear system of at most 8 unknowns on the optimal
active set. Two ways to find that set (argument ``ptol`` of :func:`solve_qp`):

- **exact** (``ptol = 0``): ``ε = 1e-6 · max(1, max hess)``, the inner solve starts from the
  face where every slack sits at its lower bound (dual feasible since their costs are
  positive), and a constraint is added when violated by more than ``1e-12`` of its scale.
- **DAQP-compatible** (``ptol = DAQP_PRIMAL_TOL``, what the flights use): DAQP's choices,
  read from its source (v0.11, with ``eps_prox = -1`` as the ``daqp`` backend calls it):
  ``ε = 1``, the inner solve starts from the unconstrained minimum of the regularised
  problem, and a constraint is added only when violated by more than ``1e-6`` in its own
  units (DAQP's ``primal_tol``). DAQP leaves a row violated by less than that alone, so an
  exact solver would fly slightly different flights (µm after a few seconds); with the
  same rule its flights agree with the ``daqp`` backend's to ~1e-11 m.

Registered in :mod:`quadcbf.qp` as the backend ``goldfarb-idnani`` (exact mode); the control
step calls it in its DAQP-compatible mode. Either way the result agrees with DAQP's
(``tests/test_compiled_qp.py``: 1e-8 relative on
100 000+ instances, the exceptions being instances where DAQP's own proximal iterations
stop early, on which a tightly converged DAQP agrees with this solver).

:func:`solve_qp_from` first tries a given working set, usually the last solve's of the same
QP, and takes it only where the search is certified to end on it: the same answer, bit for
bit, sooner (``docs/maths.md``, "Starting from the last working set").

Status codes are those of :class:`quadcbf.qp.QPStatus`: ``0`` optimal, ``1`` infeasible,
``2`` failed (iteration limit, singular or non-finite data).
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit
from numpy.typing import NDArray

from quadcbf.errors import QuadcbfError
from quadcbf.kernels.options import INLINED
from quadcbf.kernels.options import UNCOUNTED
from quadcbf.qp.problem import QP
from quadcbf.qp.problem import QPResult
from quadcbf.qp.problem import QPStatus

Array = NDArray[np.float64]

#: The backend name of this solver in :mod:`quadcbf.qp`.
NAME = "goldfarb-idnani"
N_MAX = 4
BIG = 1e30  # |bound| >= BIG is no bound (DAQP's convention)
EPS_PROX = 1e-6  # exact mode: ε of the semi-proximal weight, relative to max(1, max hess)
MAX_OUTER = 60
PRIMAL_TOL = 1e-12  # a constraint is added when violated by more than this (relative)
DAQP_PRIMAL_TOL = 1e-6  # DAQP's default primal_tol: an absolute violation, in row units
DAQP_EPS_PROX = 1.0  # DAQP's proximal weight with eps_prox = -1
CHECK_TOL = 1e-9  # feasibility and multiplier-sign tolerance of the polish (relative)
DEP_TOL = 1e-24  # |d₂|² <= DEP_TOL |d|²: the new normal depends on the active ones

OPTIMAL, INFEASIBLE, FAILED = int(QPStatus.OPTIMAL), int(QPStatus.INFEASIBLE), int(QPStatus.FAILED)

# float workspace layout (n = N_MAX)
_J = 0
_R = _J + N_MAX * N_MAX
_U = _R + N_MAX * N_MAX
_D = _U + N_MAX + 1
_Z = _D + N_MAX
_RR = _Z + N_MAX
_G = _RR + N_MAX
_F = _G + N_MAX
_XB = _F + N_MAX
_XP = _XB + N_MAX
_K = _XP + N_MAX
_KW = 2 * N_MAX + 1
_KS = _K + 2 * N_MAX * _KW
_FW_FIXED = _KS + 2 * N_MAX
# int workspace: active constraint index [N_MAX], side [N_MAX], working-set size, whether
# the start set settled the solve, then per-constraint side marks
INT_WORK_Q = 2 * N_MAX
INT_WORK_FROM_START = 2 * N_MAX + 1
_INT_WORK_FIXED = 2 * N_MAX + 2
U_OFFSET = _U  # float_work[U_OFFSET + j]: multiplier of active constraint j at the answer
#: length of a start set (:func:`solve_qp_from`): its size, then each constraint's code
START_SIZE = 1 + N_MAX
WARM_SLACK = 1e-7  # a start set's margins (:func:`_margin`): relative to a constraint's scale
WARM_PTOL = 100.0  # plus this many primal tolerances (the DAQP-compatible mode's window)


@njit(cache=True)
def float_workspace_size(m_max):  # type: ignore[no-untyped-def]
    """Length of the float workspace of :func:`solve_qp` for up to ``m_max`` rows."""
    return _FW_FIXED + 2 * (m_max + N_MAX)


@njit(cache=True)
def int_workspace_size(m_max):  # type: ignore[no-untyped-def]
    """Length of the int workspace of :func:`solve_qp` for up to ``m_max`` rows."""
    return _INT_WORK_FIXED + m_max + N_MAX


def make_workspace(m_max: int) -> tuple[Array, NDArray[np.int64]]:
    """Float and integer scratch for :func:`solve_qp` with up to ``m_max`` rows."""
    return np.zeros(float_workspace_size(m_max)), np.zeros(
        int_workspace_size(m_max), dtype=np.int64
    )


@njit(**UNCOUNTED)
def multipliers(n, m, float_work, int_work, duals):  # type: ignore[no-untyped-def]
    """``duals[:n + m]``: the multiplier of each bound and row at the last answer of
    :func:`solve_qp` (0 for the inactive ones)."""
    for i in range(n + m):
        duals[i] = 0.0
    for j in range(int_work[INT_WORK_Q]):
        duals[int_work[j]] = float_work[U_OFFSET + j]


@njit(**INLINED)
def _working_set(int_work, marks):  # type: ignore[no-untyped-def]
    """Views of the working set in the int workspace: its constraint numbers and sides
    (:data:`N_MAX` each) and the first ``marks`` per-constraint side marks (0: not in it)."""
    return (int_work[0:N_MAX], int_work[N_MAX : 2 * N_MAX],
            int_work[_INT_WORK_FIXED : _INT_WORK_FIXED + marks])


@njit(**INLINED)
def _empty_working_set(int_work, marks):  # type: ignore[no-untyped-def]
    """:func:`_working_set`'s views with its ``marks`` side marks cleared (no constraint in
    the set), for a solve or a start set built from nothing."""
    act, side, mark = _working_set(int_work, marks)
    for c in range(marks):
        mark[c] = 0
    return act, side, mark


@njit(**INLINED)
def _bound_of(c, s, n, lb, ub, lower, upper):  # type: ignore[no-untyped-def]
    """``b`` of the one-sided constraint ``Nᵀx >= b`` (side ``s`` = +1 lower, -1 upper)."""
    if c < n:
        return lb[c] if s > 0 else -ub[c]
    return lower[c - n] if s > 0 else -upper[c - n]


@njit(**INLINED)
def _bounds_of(c, n, lb, ub, lower, upper):  # type: ignore[no-untyped-def]
    """``(low, high)`` of constraint ``c``: ``low <= Nᵀx <= high`` (either may be ±BIG)."""
    if c < n:
        return lb[c], ub[c]
    return lower[c - n], upper[c - n]


@njit(**INLINED)
def _dot_row(c, s, n, A, x):  # type: ignore[no-untyped-def]
    """``Nᵀx`` of constraint ``c`` with side ``s``."""
    if c < n:
        return s * x[c]
    j = c - n
    acc = 0.0
    for i in range(n):
        acc += A[j, i] * x[i]
    return s * acc


@njit(**INLINED)
def _jt_normal(c, s, n, A, J, d):  # type: ignore[no-untyped-def]
    """``d = Jᵀ N`` for the normal ``N`` of constraint ``c`` with side ``s``."""
    if c < n:
        for k in range(n):
            d[k] = s * J[c * N_MAX + k]
        return
    j = c - n
    for k in range(n):
        acc = 0.0
        for i in range(n):
            acc += J[i * N_MAX + k] * A[j, i]
        d[k] = s * acc


@njit(**INLINED)
def _givens(a, b):  # type: ignore[no-untyped-def]
    """``(ρ, cos, sin)`` of the rotation taking ``(a, b)`` to ``(ρ, 0)``, ``ρ = |(a, b)|``."""
    rho = math.hypot(a, b)
    return rho, a / rho, b / rho


@njit(**INLINED)
def _rotate(M, first, stop, i, j, cos, sin, lines, along):  # type: ignore[no-untyped-def]
    """Lines ``i``, ``j`` of the flat matrix ``M`` (entry ``(line, e)`` at
    ``line·lines + e·along``), from entry ``first`` to ``stop``, become ``cos·Mᵢ + sin·Mⱼ``,
    ``-sin·Mᵢ + cos·Mⱼ``: columns of a row-major ``N_MAX × N_MAX`` matrix with
    ``lines, along = 1, N_MAX``, rows with ``N_MAX, 1``."""
    for e in range(first, stop):
        at_i = i * lines + e * along
        at_j = j * lines + e * along
        mi = M[at_i]
        mj = M[at_j]
        M[at_i] = cos * mi + sin * mj
        M[at_j] = -sin * mi + cos * mj


@njit(**UNCOUNTED)
def _add_active(n, q, J, R, d):  # type: ignore[no-untyped-def]
    """Rotate ``d[q:]`` onto ``d[q]`` (columns of ``J`` follow) and append column ``q`` of
    ``R``. Returns ``False`` if the new normal depends on the active ones."""
    for i in range(n - 1, q, -1):
        if d[i] == 0.0:
            continue
        rho, cos, sin = _givens(d[i - 1], d[i])
        d[i - 1] = rho
        d[i] = 0.0
        _rotate(J, 0, n, i - 1, i, cos, sin, 1, N_MAX)
    for k in range(q + 1):
        R[k * N_MAX + q] = d[k]
    return d[q] != 0.0


@njit(**UNCOUNTED)
def _drop_active(n, q, k, J, R, u, act, side):  # type: ignore[no-untyped-def]
    """Remove active constraint number ``k`` of ``q`` and restore ``R`` to triangular."""
    for j in range(k, q - 1):
        for i in range(q):
            R[i * N_MAX + j] = R[i * N_MAX + (j + 1)]
        u[j] = u[j + 1]
        act[j] = act[j + 1]
        side[j] = side[j + 1]
    for i in range(q):
        R[i * N_MAX + (q - 1)] = 0.0
    for i in range(k, q - 1):
        if R[(i + 1) * N_MAX + i] == 0.0:
            continue
        _, cos, sin = _givens(R[i * N_MAX + i], R[(i + 1) * N_MAX + i])
        _rotate(R, i, q - 1, i, i + 1, cos, sin, N_MAX, 1)  # rows i, i + 1 of R
        _rotate(J, 0, n, i, i + 1, cos, sin, 1, N_MAX)
    return q - 1


@njit(**UNCOUNTED)
def _dual_step(q, t, u, r):  # type: ignore[no-untyped-def]
    """A step of length ``t`` along the dual direction: ``u[:q] -= t·r[:q]``, ``u[q] += t``."""
    for k in range(q):
        u[k] -= t * r[k]
    u[q] += t


@njit(**UNCOUNTED)
def _drop_carrying(n, q, k, J, R, u, act, side, mark):  # type: ignore[no-untyped-def]
    """Drop active constraint number ``k`` (:func:`_drop_active`), carrying the entering
    constraint's multiplier ``u[q]`` to its new slot; returns the new ``q``."""
    entering = u[q]
    mark[act[k]] = 0
    q = _drop_active(n, q, k, J, R, u, act, side)
    u[q] = entering
    return q


@njit(**UNCOUNTED)
def _goldfarb_idnani(  # type: ignore[no-untyped-def]
    n, m, hess, g, f, A, lower, upper, lb, ub, rnorm, cscale, x, float_work, int_work, ptol
):
    """Dual active-set solve of the strictly convex QP with Hessian ``diag(g)``.

    Returns ``(status, q)``; the working set is ``int_work[:q]`` (constraint numbers, bounds first
    then rows) with sides ``int_work[N_MAX:N_MAX+q]`` and multipliers ``float_work[_U:_U+q]``.
    """
    J = float_work[_J : _J + N_MAX * N_MAX]
    R = float_work[_R : _R + N_MAX * N_MAX]
    u = float_work[_U : _U + N_MAX + 1]
    d = float_work[_D : _D + N_MAX]
    z = float_work[_Z : _Z + N_MAX]
    r = float_work[_RR : _RR + N_MAX]
    act, side, mark = _empty_working_set(int_work, n + m)
    # J, R (row-major N_MAX × N_MAX) and the polish's K are flat views: a reshape per
    # solve called numba's reshape helper; explicit loops, as slice assignment measured 3 %
    # slower here
    for i in range(N_MAX):
        for k in range(N_MAX):
            J[i * N_MAX + k] = 0.0
            R[i * N_MAX + k] = 0.0
    for i in range(n):
        J[i * N_MAX + i] = 1.0 / math.sqrt(g[i])
        x[i] = -f[i] / g[i]
    q = 0
    # exact mode: regularised slacks at their lower bounds (multiplier g lb + f >= 0), a
    # dual feasible start that keeps the iterates at the problem's scale; the
    # DAQP-compatible mode starts from the unconstrained minimum, as DAQP does
    for i in range(n):
        if ptol == 0.0 and hess[i] == 0.0 and lb[i] > -BIG and x[i] < lb[i]:
            mult = g[i] * lb[i] + f[i]
            if mult >= 0.0:
                _jt_normal(i, 1, n, A, J, d)
                _add_active(n, q, J, R, d)
                act[q] = i
                side[q] = 1
                u[q] = mult
                mark[i] = 1
                x[i] = lb[i]
                q += 1
    max_iter = 10 * (n + m) + 50
    it = 0
    while True:
        # step 1: the most violated constraint (violation / row norm)
        best = 0.0
        p = -1
        sp = 0
        for c in range(n + m):
            val = _dot_row(c, 1, n, A, x)
            for lower_first in range(2):  # the lower bound, then the upper one
                sense = 1 - 2 * lower_first
                bound = _bound_of(c, sense, n, lb, ub, lower, upper)
                shortfall = bound - sense * val
                # shortfall > max(PRIMAL_TOL scale, ptol), the scale computed only if needed
                if (
                    mark[c] != sense and bound > -BIG and shortfall > ptol
                    and shortfall > PRIMAL_TOL * _scale_of(c, n, A, lower, upper, lb, ub, cscale)
                ):
                    nrm = _norm_of(c, n, A, g, rnorm)
                    if nrm == 0.0:
                        return INFEASIBLE, q
                    v = shortfall / nrm
                    if v > best:
                        best = v
                        p = c
                        sp = sense
        if p < 0:
            return OPTIMAL, q
        bp = _bound_of(p, sp, n, lb, ub, lower, upper)
        u[q] = 0.0
        while True:
            it += 1
            if it > max_iter:
                return FAILED, q
            # step 2a: primal direction z = J₂ d₂ and dual direction r = R⁻¹ d₁
            _jt_normal(p, sp, n, A, J, d)
            d2 = 0.0
            dd = 0.0
            for k in range(n):
                dd += d[k] * d[k]
                if k >= q:
                    d2 += d[k] * d[k]
            for i in range(n):
                acc = 0.0
                for k in range(q, n):
                    acc += J[i * N_MAX + k] * d[k]
                z[i] = acc
            for k in range(q - 1, -1, -1):
                acc = d[k]
                for j in range(k + 1, q):
                    acc -= R[k * N_MAX + j] * r[j]
                r[k] = acc / R[k * N_MAX + k]
            # step 2b: partial (dual) step t1 and full step t2
            t1 = math.inf
            kdrop = -1
            for k in range(q):
                if r[k] > 0.0:
                    tk = u[k] / r[k]
                    if tk < t1:
                        t1 = tk
                        kdrop = k
            dependent = d2 <= DEP_TOL * dd
            if dependent:
                if kdrop < 0:
                    return INFEASIBLE, q
                _dual_step(q, t1, u, r)
                q = _drop_carrying(n, q, kdrop, J, R, u, act, side, mark)
                continue
            viol = bp - _dot_row(p, sp, n, A, x)
            t2 = viol / d2
            if t2 < 0.0:
                t2 = 0.0
            t = t2 if t2 <= t1 else t1
            for i in range(n):
                x[i] += t * z[i]
            _dual_step(q, t, u, r)
            if t2 <= t1:
                up = u[q]
                if not _add_active(n, q, J, R, d):
                    return FAILED, q
                act[q] = p
                side[q] = sp
                u[q] = up
                mark[p] = sp
                q += 1
                break
            q = _drop_carrying(n, q, kdrop, J, R, u, act, side, mark)


@njit(**UNCOUNTED)
def _canonical(q, float_work, int_work):  # type: ignore[no-untyped-def]
    """Sort the working set (constraint numbers, sides, multipliers) by constraint number,
    so that the KKT system of a set is the same however the set was found."""
    act, side, _ = _working_set(int_work, 0)
    u = float_work[_U : _U + N_MAX + 1]
    for i in range(1, q):
        c, s, lam = act[i], side[i], u[i]
        j = i - 1
        while j >= 0 and act[j] > c:
            act[j + 1], side[j + 1], u[j + 1] = act[j], side[j], u[j]
            j -= 1
        act[j + 1], side[j + 1], u[j + 1] = c, s, lam


@njit(**INLINED)
def _fixes_slacks(n, hess, mark):  # type: ignore[no-untyped-def]
    """Whether every variable without curvature (``hess = 0``) is held at a bound by the
    working set (``mark``)."""
    for i in range(n):  # noqa: SIM110 (a loop numba compiles)
        if hess[i] == 0.0 and mark[i] == 0:
            return False
    return True


@njit(**INLINED)
def _back_substitute(M, width, size, out, at):  # type: ignore[no-untyped-def]
    """``out[at:at + size]`` solving the upper triangular ``size × size`` system held in the
    flat ``M`` (row stride ``width``), its right-hand side in column ``size``."""
    for i in range(size - 1, -1, -1):
        acc = M[i * width + size]
        for j in range(i + 1, size):
            acc -= M[i * width + j] * out[at + j]
        out[at + i] = acc / M[i * width + i]


@njit(**UNCOUNTED)
def _reduced_kkt(n, hess, f, A, lower, upper, lb, ub, q, float_work, int_work, sol):  # type: ignore[no-untyped-def]
    """``sol[:n] = x``, ``sol[n:n + q] = λ`` of the KKT system on the (sorted) working set
    when every variable without curvature is held at a bound by it (:func:`_fixes_slacks`):
    the held variables at their bounds, the free ones ``x_F = H_F⁻¹ (N_Fᵀ λ_R - f_F)`` with
    the rows' multipliers from the Schur complement ``S λ_R = b_R - N_H x_H + N_F H_F⁻¹ f_F``,
    ``S = N_F H_F⁻¹ N_Fᵀ`` (``N``: the set's rows, signed by side), then each bound's
    multiplier from its variable's stationarity. Returns ``False`` if ``S`` is singular."""
    act, side, mark = _working_set(int_work, n)
    S = float_work[_K : _K + 2 * N_MAX * _KW]
    held = 0  # the set's bounds come first (sorted), then its rows
    while held < q and act[held] < n:
        held += 1
    rows = q - held
    width = rows + 1
    for i in range(n):
        sol[i] = 0.0
    for jj in range(held):  # the bound s x_c >= b: x_c = s b
        sol[act[jj]] = side[jj] * _bound_of(act[jj], side[jj], n, lb, ub, lower, upper)
    s_max = 0.0
    for a in range(rows):
        ra = act[held + a] - n
        sa = side[held + a]
        rhs = _bound_of(act[held + a], sa, n, lb, ub, lower, upper)
        for i in range(n):
            if mark[i] != 0:
                rhs -= sa * A[ra, i] * sol[i]
            else:
                rhs += sa * A[ra, i] * f[i] / hess[i]
        for b in range(rows):
            rb = act[held + b] - n
            sb = side[held + b]
            acc = 0.0
            for i in range(n):
                if mark[i] == 0:
                    acc += (sa * A[ra, i]) * (sb * A[rb, i]) / hess[i]
            S[a * width + b] = acc
        S[a * width + rows] = rhs
        s_max = max(s_max, S[a * width + a])
    for col in range(rows):  # S is positive definite when regular: no pivoting
        pivot = S[col * width + col]
        if not pivot > 1e-13 * s_max:
            return False
        for i in range(col + 1, rows):
            fac = S[i * width + col] / pivot
            if fac != 0.0:
                for j in range(col, width):
                    S[i * width + j] -= fac * S[col * width + j]
    _back_substitute(S, width, rows, sol, n + held)
    for i in range(n):
        if mark[i] == 0:
            acc = -f[i]
            for a in range(rows):
                acc += side[held + a] * A[act[held + a] - n, i] * sol[n + held + a]
            sol[i] = acc / hess[i]
    for jj in range(held):
        c = act[jj]
        acc = hess[c] * sol[c] + f[c]
        for a in range(rows):
            acc -= side[held + a] * A[act[held + a] - n, c] * sol[n + held + a]
        sol[n + jj] = side[jj] * acc
    return True


@njit(**UNCOUNTED)
def _full_kkt(n, hess, f, A, lower, upper, lb, ub, q, float_work, int_work, sol):  # type: ignore[no-untyped-def]
    """``sol[:n] = x``, ``sol[n:n + q] = λ`` of the whole KKT system on the working set, by
    Gaussian elimination with partial pivoting; ``False`` if it is singular."""
    act, side, _ = _working_set(int_work, 0)
    K = float_work[_K : _K + 2 * N_MAX * _KW]
    size = n + q
    for i in range(size):
        for j in range(size + 1):
            K[i * _KW + j] = 0.0
    # stationarity rows: h_i x_i - Σ_j λ_j N_ji = -f_i ; active rows: N_j x = b_j
    for i in range(n):
        K[i * _KW + i] = hess[i]
        K[i * _KW + size] = -f[i]
    for jj in range(q):
        c = act[jj]
        s = side[jj]
        if c < n:
            K[c * _KW + (n + jj)] = -s
            K[(n + jj) * _KW + c] = s
        else:
            for i in range(n):
                K[i * _KW + (n + jj)] = -s * A[c - n, i]
                K[(n + jj) * _KW + i] = s * A[c - n, i]
        K[(n + jj) * _KW + size] = _bound_of(c, s, n, lb, ub, lower, upper)
    kmax = 0.0
    for i in range(size):
        for j in range(size):
            v = abs(K[i * _KW + j])
            if v > kmax:
                kmax = v
    for col in range(size):
        piv = col
        pv = abs(K[col * _KW + col])
        for i in range(col + 1, size):
            if abs(K[i * _KW + col]) > pv:
                pv = abs(K[i * _KW + col])
                piv = i
        if pv <= 1e-13 * kmax:
            return False
        if piv != col:
            for j in range(col, size + 1):
                tmp = K[col * _KW + j]
                K[col * _KW + j] = K[piv * _KW + j]
                K[piv * _KW + j] = tmp
        for i in range(col + 1, size):
            fac = K[i * _KW + col] / K[col * _KW + col]
            if fac != 0.0:
                for j in range(col, size + 1):
                    K[i * _KW + j] -= fac * K[col * _KW + j]
    _back_substitute(K, _KW, size, sol, 0)
    return True


@njit(**UNCOUNTED)
def _polish(n, m, hess, f, A, lower, upper, lb, ub, cscale, q, x, float_work, int_work, ptol):  # type: ignore[no-untyped-def]
    """Solve the unregularised KKT system on the (sorted) working set (:func:`_reduced_kkt`
    when it applies, else or if that is singular :func:`_full_kkt`: the choice depends on
    the set alone); ``x`` and the multipliers get the answer if it is regular, primal
    feasible and dual feasible. Returns whether it was accepted."""
    _, _, mark = _working_set(int_work, n + m)
    sol = float_work[_KS : _KS + 2 * N_MAX]
    xp = float_work[_XP : _XP + N_MAX]
    if not (
        _fixes_slacks(n, hess, mark)
        and _reduced_kkt(n, hess, f, A, lower, upper, lb, ub, q, float_work, int_work, sol)
    ) and not _full_kkt(n, hess, f, A, lower, upper, lb, ub, q, float_work, int_work, sol):
        return False
    lam_max = 0.0
    for jj in range(q):
        if abs(sol[n + jj]) > lam_max:
            lam_max = abs(sol[n + jj])
    for jj in range(q):
        if not sol[n + jj] >= -CHECK_TOL * (1.0 + lam_max):
            return False
    xmax = 0.0
    for i in range(n):
        xp[i] = sol[i]
        if not math.isfinite(xp[i]):
            return False
        if abs(xp[i]) > xmax:
            xmax = abs(xp[i])
    for c in range(n + m):
        low, high = _bounds_of(c, n, lb, ub, lower, upper)
        val = _dot_row(c, 1, n, A, xp)
        # each side with a bound (_bound_of: b = low, or -high): its excess b - Nᵀx beyond
        # max(CHECK_TOL scale (1 + xmax), ptol) refuses the set, the scale computed only if
        # needed
        for excess, bounded in ((low - val, low > -BIG), (-high + val, -high > -BIG)):
            if (
                bounded and excess > ptol
                and excess > CHECK_TOL * _scale_of(c, n, A, lower, upper, lb, ub, cscale)
                * (1.0 + xmax)
            ):
                return False
    u = float_work[_U : _U + N_MAX + 1]
    for i in range(n):
        x[i] = xp[i]
    for jj in range(q):
        u[jj] = sol[n + jj]
    return True


@njit(**INLINED)
def _scale_of(c, n, A, lower, upper, lb, ub, cscale):  # type: ignore[no-untyped-def]
    """Constraint ``c``'s scale, ``1 + |its largest finite bound|`` (plus ``|A_j|`` for a
    row), to which its tolerances are relative; computed the first time a solve needs it
    (a violation beyond the primal tolerance) and kept in ``cscale[c]`` (``-1``: not yet)."""
    scale = cscale[c]
    if scale >= 0.0:
        return scale
    if c < n:
        scale = 1.0 + _finite_magnitude(lb[c], ub[c])
    else:
        j = c - n
        acc = 0.0
        for i in range(n):
            acc += A[j, i] * A[j, i]
        scale = 1.0 + _finite_magnitude(lower[j], upper[j]) + math.sqrt(acc)
    cscale[c] = scale
    return scale


@njit(**UNCOUNTED)
def _metric(n, m, hess, A, eps, g, rnorm):  # type: ignore[no-untyped-def]
    """The regularised Hessian ``g``; every constraint's norm in its metric is forgotten
    (``rnorm = -1``: :func:`_norm_of` computes it when the constraint is first violated)."""
    for i in range(n):
        g[i] = eps if hess[i] == 0.0 else hess[i]
    for c in range(n + m):
        rnorm[c] = -1.0


@njit(**INLINED)
def _norm_of(c, n, A, g, rnorm):  # type: ignore[no-untyped-def]
    """Constraint ``c``'s norm in the metric of ``g``, ``|N diag(g)^-1/2|``, by which the
    most violated constraint is chosen (DAQP's normalised slack); computed once per
    :func:`_metric` and kept in ``rnorm[c]``. Only violated constraints need it, so the
    others' (a division per entry and a root) are never computed."""
    nrm = rnorm[c]
    if nrm >= 0.0:
        return nrm
    if c < n:
        nrm = 1.0 / math.sqrt(g[c])
    else:
        acc = 0.0
        for i in range(n):
            acc += A[c - n, i] * A[c - n, i] / g[i]
        nrm = math.sqrt(acc)
    rnorm[c] = nrm
    return nrm


@njit(**INLINED)
def _finite_magnitude(lo, hi):  # type: ignore[no-untyped-def]
    """The larger of ``|lo|`` and ``|hi|`` among the finite bounds (0 if neither is)."""
    b = 0.0
    if abs(lo) < BIG:
        b = abs(lo)
    if abs(hi) < BIG and abs(hi) > b:
        b = abs(hi)
    return b


@njit(**UNCOUNTED)
def _checked(hess, f, A, lower, upper, lb, ub, n, m, float_work):  # type: ignore[no-untyped-def]
    """Whether the data can be solved (``1 <= n <= N_MAX``, finite costs and rows, ``hess >=
    0``, no NaN bound); every constraint's scale is forgotten (:func:`_scale_of`)."""
    cscale = float_work[_FW_FIXED + n + m : _FW_FIXED + 2 * (n + m)]
    if n > N_MAX or n < 1:
        return False
    for i in range(n):
        if not (math.isfinite(hess[i]) and math.isfinite(f[i])) or hess[i] < 0.0:
            return False
        if math.isnan(lb[i]) or math.isnan(ub[i]):
            return False
        cscale[i] = -1.0  # not computed yet (:func:`_scale_of`)
    for j in range(m):
        for i in range(n):
            if not math.isfinite(A[j, i]):
                return False
        if math.isnan(lower[j]) or math.isnan(upper[j]):
            return False
        cscale[n + j] = -1.0
    return True


@njit(**UNCOUNTED)
def _search(hess, f, A, lower, upper, lb, ub, n, m, x, float_work, int_work, ptol):  # type: ignore[no-untyped-def]
    """Steps 1-3 of the module docstring on checked data (:func:`_checked`)."""
    g = float_work[_G : _G + N_MAX]
    fr = float_work[_F : _F + N_MAX]
    xb = float_work[_XB : _XB + N_MAX]
    rnorm = float_work[_FW_FIXED : _FW_FIXED + n + m]
    cscale = float_work[_FW_FIXED + n + m : _FW_FIXED + 2 * (n + m)]
    hmax = 1.0
    n_prox = 0
    for i in range(n):
        hmax = max(hmax, hess[i])
        if hess[i] == 0.0:
            n_prox += 1
    mode_tol = ptol
    eps = DAQP_EPS_PROX if mode_tol > 0.0 else EPS_PROX * hmax
    _metric(n, m, hess, A, eps, g, rnorm)
    for i in range(n):
        xb[i] = 0.0
    for _outer in range(MAX_OUTER):
        for i in range(n):
            fr[i] = f[i] - eps * xb[i] if hess[i] == 0.0 else f[i]
        status, q = _goldfarb_idnani(
            n, m, hess, g, fr, A, lower, upper, lb, ub, rnorm, cscale, x, float_work, int_work,
            mode_tol
        )
        int_work[INT_WORK_Q] = q
        if status != OPTIMAL:
            return status
        _canonical(q, float_work, int_work)
        if _polish(n, m, hess, f, A, lower, upper, lb, ub, cscale, q, x, float_work, int_work,
                   mode_tol):
            return OPTIMAL
        if n_prox == 0:
            return OPTIMAL
        if mode_tol > 0.0:
            # DAQP's path did not identify the answer (DAQP would go on with slow
            # proximal steps): finish in the exact mode, from this point
            mode_tol = 0.0
            eps = EPS_PROX * hmax
            _metric(n, m, hess, A, eps, g, rnorm)
        diff = 0.0
        scale = 1.0
        for i in range(n):
            if abs(x[i] - xb[i]) > diff:
                diff = abs(x[i] - xb[i])
            if abs(x[i]) > scale:
                scale = abs(x[i])
            xb[i] = x[i]
        if diff <= 1e-13 * scale:
            return OPTIMAL
    return FAILED


@njit(**UNCOUNTED)
def solve_qp(hess, f, A, lower, upper, lb, ub, n, m, x, float_work, int_work, ptol=0.0):  # type: ignore[no-untyped-def]
    """Solve the QP of the module docstring; ``x[:n]`` receives the answer.

    ``A`` may be a larger buffer: only ``A[:m, :n]``, ``lower[:m]``, ``upper[:m]``,
    ``hess[:n]`` ... are read. ``float_work, int_work`` come from :func:`make_workspace`.
    Returns the status code (0 optimal, 1 infeasible, 2 failed).
    """
    int_work[INT_WORK_FROM_START] = 0
    if not _checked(hess, f, A, lower, upper, lb, ub, n, m, float_work):
        return FAILED
    return _search(hess, f, A, lower, upper, lb, ub, n, m, x, float_work, int_work, ptol)


@njit(**INLINED)
def _margin(c, n, A, lower, upper, lb, ub, ptol, xmax):  # type: ignore[no-untyped-def]
    """How far, in its own units, constraint ``c`` must be from changing its place in the
    working set for a start set to be certified (:func:`solve_qp_from`): ``WARM_PTOL ptol +
    WARM_SLACK (1 + |its largest finite bound| + |A_j|₁) (1 + max |x|)`` (the 1-norm: no
    root, and no smaller than the scale the tolerances use)."""
    if c < n:
        scale = 1.0 + _finite_magnitude(lb[c], ub[c])
    else:
        j = c - n
        scale = 1.0 + _finite_magnitude(lower[j], upper[j])
        for i in range(n):
            scale += abs(A[j, i])
    return WARM_PTOL * ptol + WARM_SLACK * scale * (1.0 + xmax)


@njit(**UNCOUNTED)
def _search_ends_on(n, m, hess, f, A, lower, upper, lb, ub, q, float_work, int_work, ptol):  # type: ignore[no-untyped-def]
    """Whether the search of :func:`solve_qp` would end on the (sorted) working set: on the
    problem the search solves first (every slack weighted ``ε``, ``Ĝ = diag(g)``, the cost
    unshifted), every constraint of the set, released alone, would be violated by more than
    its :func:`_margin`, and every other constraint holds by more than its margin at that
    problem's answer on the set. The search stops when nothing is violated by more than the
    primal tolerance, which the margins exceed.

    On the set, ``S = N_W Ĝ⁻¹ N_Wᵀ``, ``λ = S⁻¹ (b_W + N_W Ĝ⁻¹ f)``, ``x = Ĝ⁻¹ (N_Wᵀ λ - f)``;
    constraint ``k`` released alone would be violated by ``λ_k / (S⁻¹)_kk``."""
    act, side, mark = _working_set(int_work, n + m)
    S = float_work[_K : _K + 2 * N_MAX * _KW]  # q rows [S | I | r] → [I | S⁻¹ | λ]
    g = float_work[_G : _G + N_MAX]
    xr = float_work[_XB : _XB + N_MAX]  # the search's own scratch: free until it runs
    lam = float_work[_RR : _RR + N_MAX]
    hmax = 1.0
    for i in range(n):
        hmax = max(hmax, hess[i])
    eps = DAQP_EPS_PROX if ptol > 0.0 else EPS_PROX * hmax
    for i in range(n):
        g[i] = hess[i] if hess[i] != 0.0 else eps
    width = 2 * q + 1
    for a in range(q):
        rhs = _bound_of(act[a], side[a], n, lb, ub, lower, upper)
        for i in range(n):
            rhs += _normal_entry(act[a], side[a], i, n, A) * f[i] / g[i]
        for b in range(q):
            acc = 0.0
            for i in range(n):
                acc += _normal_entry(act[a], side[a], i, n, A) * _normal_entry(
                    act[b], side[b], i, n, A
                ) / g[i]
            S[a * width + b] = acc
            S[a * width + q + b] = 1.0 if a == b else 0.0
        S[a * width + 2 * q] = rhs
    for col in range(q):  # S is positive definite when the set is regular: no pivoting
        pivot = S[col * width + col]
        if not pivot > 0.0:
            return False
        for j in range(width):
            S[col * width + j] /= pivot
        for i in range(q):
            if i != col:
                fac = S[i * width + col]
                if fac != 0.0:
                    for j in range(width):
                        S[i * width + j] -= fac * S[col * width + j]
    for k in range(q):
        lam[k] = S[k * width + 2 * q]
    xmax = 0.0
    for i in range(n):
        acc = -f[i]
        for k in range(q):
            acc += _normal_entry(act[k], side[k], i, n, A) * lam[k]
        xr[i] = acc / g[i]
        xmax = max(xmax, abs(xr[i]))
    for k in range(q):
        inverse_kk = S[k * width + q + k]
        if not (inverse_kk > 0.0 and lam[k] > inverse_kk * _margin(
            act[k], n, A, lower, upper, lb, ub, ptol, xmax
        )):
            return False
    for c in range(n + m):
        # each side not in the set (the lower is +1, the upper -1 in ``mark``) that has a
        # bound: ``b - Nᵀx > -margin`` fails, with ``N``, ``b`` its (_bound_of) normal and
        # bound; the value and the margin are computed once for both sides
        low, high = _bounds_of(c, n, lb, ub, lower, upper)
        check_low = mark[c] != 1 and low > -BIG
        check_high = mark[c] != -1 and -high > -BIG
        if not (check_low or check_high):
            continue
        val = _dot_row(c, 1, n, A, xr)
        margin = _margin(c, n, A, lower, upper, lb, ub, ptol, xmax)
        if check_low and low - val > -margin:
            return False
        if check_high and -high + val > -margin:
            return False
    return True


@njit(**INLINED)
def _normal_entry(c, s, i, n, A):  # type: ignore[no-untyped-def]
    """Entry ``i`` of the normal of constraint ``c`` with side ``s``."""
    if c < n:
        return float(s) if i == c else 0.0
    return s * A[c - n, i]


@njit(**UNCOUNTED)
def _settled_by(hess, f, A, lower, upper, lb, ub, n, m, x, float_work, int_work, ptol, start):  # type: ignore[no-untyped-def]
    """Whether the working set ``start`` (:func:`solve_qp_from`) settles the solve: its
    polish accepted (:func:`_polish`, ``x`` then holds it) and the search certified to end
    on it (:func:`_search_ends_on`)."""
    if not 1.0 <= start[0] <= n:  # none (0), or not a start set at all (NaN)
        return False
    q = int(start[0])
    act, side, mark = _empty_working_set(int_work, n + m)
    for jj in range(q):
        code = int(start[1 + jj])
        c = code // 2
        s = 1 if code % 2 == 1 else -1
        if code < 0 or c >= n + m or mark[c] != 0:
            return False
        if _bound_of(c, s, n, lb, ub, lower, upper) <= -BIG:
            return False
        act[jj] = c
        side[jj] = s
        mark[c] = s
    int_work[INT_WORK_Q] = q
    _canonical(q, float_work, int_work)
    cscale = float_work[_FW_FIXED + n + m : _FW_FIXED + 2 * (n + m)]
    # whether the search would end on the set, then the polish it would end with
    return _search_ends_on(
        n, m, hess, f, A, lower, upper, lb, ub, q, float_work, int_work, ptol
    ) and _polish(n, m, hess, f, A, lower, upper, lb, ub, cscale, q, x, float_work, int_work,
                  ptol)


@njit(**UNCOUNTED)
def solve_qp_from(hess, f, A, lower, upper, lb, ub, n, m, x, float_work, int_work, ptol, start):  # type: ignore[no-untyped-def]
    """:func:`solve_qp`, trying first the working set ``start`` (``start[0]`` constraints,
    then each one's code ``2 c + (1 if its lower side else 0)``; :data:`START_SIZE` numbers),
    usually the last solve's of the same QP. ``start`` then holds this solve's set (none, 0,
    unless optimal); ``int_work[INT_WORK_FROM_START]`` says whether ``start`` settled it.

    ``start`` settles the solve only when the search of :func:`solve_qp` is certified to end
    on the same set (:func:`_search_ends_on`: each of its constraints released alone, and
    every other one, beyond a margin larger than the primal tolerance) and the polish accepts
    it; the search would then polish the same sorted set with the same arithmetic, so the
    answer, status and multipliers are the search's, bit for bit (``docs/maths.md``,
    ``tests/test_compiled_qp.py``). Anything else (a weakly active constraint, one near its
    bound, a row the DAQP-compatible search would leave out, another set) goes to the
    search."""
    int_work[INT_WORK_FROM_START] = 0
    if not _checked(hess, f, A, lower, upper, lb, ub, n, m, float_work):
        start[0] = 0.0
        return FAILED
    if _settled_by(hess, f, A, lower, upper, lb, ub, n, m, x, float_work, int_work, ptol, start):
        int_work[INT_WORK_FROM_START] = 1
        status = OPTIMAL
    else:
        status = _search(hess, f, A, lower, upper, lb, ub, n, m, x, float_work, int_work, ptol)
    q = int_work[INT_WORK_Q] if status == OPTIMAL else 0
    start[0] = q
    for jj in range(q):
        start[1 + jj] = 2 * int_work[jj] + (1 if int_work[N_MAX + jj] > 0 else 0)
    return status


@njit(cache=True, error_model="numpy")
def solve_batch(hess, f, A, lower, upper, lb, ub, n, m, x, status, ptol=0.0):  # type: ignore[no-untyped-def]
    """Solve ``K`` padded instances (leading axis) in one compiled loop."""
    float_work = np.zeros(float_workspace_size(A.shape[1]))
    int_work = np.zeros(int_workspace_size(A.shape[1]), dtype=np.int64)
    for k in range(hess.shape[0]):
        status[k] = solve_qp(
            hess[k], f[k], A[k], lower[k], upper[k], lb[k], ub[k], n[k], m[k], x[k], float_work,
            int_work, ptol
        )


def diagonal_of(H: Array) -> Array:
    """The diagonal of ``H``; raises :class:`QuadcbfError` if ``H`` is not diagonal with a
    non-negative diagonal (the only Hessians this solver takes)."""
    H = np.asarray(H, dtype=float)
    hess = np.diag(H).copy()
    if np.any(H - np.diag(hess)) or np.any(hess < 0):
        raise QuadcbfError(f"solver: {NAME} needs a diagonal Hessian with non-negative entries")
    return hess


def solve(qp: QP, primal_tol: float = 0.0) -> QPResult:
    """Solve a :class:`quadcbf.qp.QP` (diagonal ``H``) like ``quadcbf.qp.solve``."""
    n, m = qp.n, qp.m
    if n > N_MAX:
        raise QuadcbfError(f"solver: {NAME} takes at most {N_MAX} variables (got {n})")
    hess = diagonal_of(qp.H)
    float_work, int_work = make_workspace(m)
    x = np.zeros(n)
    A = np.ascontiguousarray(qp.A, dtype=float).reshape(m, n)
    t0 = time.perf_counter()
    code = solve_qp(
        hess, np.asarray(qp.f, dtype=float), A, np.asarray(qp.lower, dtype=float),
        np.asarray(qp.upper, dtype=float), np.asarray(qp.lb, dtype=float),
        np.asarray(qp.ub, dtype=float), n, m, x, float_work, int_work, primal_tol,
    )
    elapsed = time.perf_counter() - t0
    status = QPStatus(int(code))
    if status != QPStatus.OPTIMAL:
        x = np.full(n, np.nan)
        return QPResult(x, status, math.nan, elapsed, NAME, int(code))
    return QPResult(x, status, qp.objective(x), elapsed, NAME, 0)
