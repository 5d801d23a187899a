"""The compiled solver (``quadcbf.qp.compiled``, backend ``goldfarb-idnani``) against DAQP
(the oracle) on tens of thousands of random instances, in its exact mode and in its
DAQP-compatible mode (the primal tolerance the flights use): the layers' own QPs, taken from
the kernels' buffers at random states and obstacle snapshots with every slack setting;
synthetic random QPs with semidefinite diagonal Hessians; and every QP the layers solved in
a few recorded flights. The instances are drawn in bulk, solved in one compiled loop and
compared in bulk."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import Any

import daqp
import numpy as np
import pytest
from numba import njit

from kernel_buffers import mapped_attitude_qp
from kernel_buffers import position_qp
from quadcbf.controllers import HierarchicalController
from quadcbf.controllers import SetPoint
from quadcbf.controllers import StraightLine
from quadcbf.controllers import hierarchical
from quadcbf.controllers.params import DAQP_PRIMAL_TOL
from quadcbf.errors import QuadcbfError
from quadcbf.qp import QP
from quadcbf.qp import QPStatus
from quadcbf.qp import buffer_solver
from quadcbf.qp import compiled as fqp
from quadcbf.qp import solve
from quadcbf.runner import run
from quadcbf.scenarios import load_scenario
from quadcbf.settings import AttitudeSettings
from quadcbf.settings import ControllerSettings
from quadcbf.settings import PositionSettings
from quadcbf.settings import VehicleParams
from quadcbf.world import Arena
from quadcbf.world import ObstacleSnapshot

N_BUILDER = 24_000
N_SYNTHETIC = 10_000
M_MAX = 64
TOL = 1e-8  # agreement, relative to 1 + max |x|
MAX_OBSTACLES = 30
MODES = pytest.mark.parametrize(
    "ptol", [DAQP_PRIMAL_TOL, 0.0], ids=["daqp-compatible", "exact"]
)


def builder_instances(rng: np.random.Generator, count: int) -> list[QP]:
    """QPs of both layers, assembled by the kernels themselves, at random states."""
    arena = Arena()
    vehicles = [
        VehicleParams(),
        VehicleParams(thrust_to_weight=None),
        VehicleParams(thrust_to_weight=1.3),
    ]
    refs = [
        SetPoint(np.array([9.0, 9.0])),
        StraightLine(np.array([1.0, 1.0]), np.array([9.0, 9.0]), 1.0),
    ]
    positions = [
        HierarchicalController(
            ControllerSettings(position=PositionSettings(
                clf_slack=clf, cbf_slack=cbf, obstacle_barrier=ob, selection=False
            )),
            veh, ref, arena,
        )
        for clf, cbf, ob, veh, ref in itertools.product(
            ("linear", "quadratic"), ("none", "separate", "shared"),
            ("time_varying", "time_invariant"), vehicles, refs,
        )
    ]
    attitudes = [
        HierarchicalController(
            ControllerSettings(
                position=PositionSettings(selection=False),
                attitude=AttitudeSettings(obstacle_barrier=o, tilt_barrier=t),
            ),
            veh, refs[0], arena,
        )
        for o, t, veh in itertools.product((True, False), (True, False), vehicles)
    ]
    # everything random is drawn at once
    n_obs = rng.integers(0, MAX_OBSTACLES + 1, count)
    states = np.column_stack([
        rng.uniform(-0.3, 10.3, count), rng.normal(0.0, 2.0, count),
        rng.uniform(-0.3, 10.3, count), rng.normal(0.0, 2.0, count),
        rng.uniform(-0.9, 0.9, count), rng.normal(0.0, 4.0, count),
    ])
    times = rng.uniform(0.0, 15.0, count)
    o_pos = rng.uniform(-1.0, 11.0, (count, MAX_OBSTACLES, 2))
    o_vel = rng.normal(0.0, 1.0, (count, MAX_OBSTACLES, 2))
    o_acc = rng.normal(0.0, 1.0, (count, MAX_OBSTACLES, 2))
    o_rad = rng.uniform(0.2, 1.0, (count, MAX_OBSTACLES))
    which = rng.integers(0, 10**6, count)
    accel = rng.normal(0.0, 4.0, (count, 2))
    position_layer = rng.uniform(size=count) < 0.5
    relaxed = rng.uniform(size=count) < 0.1  # the fallback QP (a separate slack of 1e6)
    qps = []
    for k in range(count):
        j = n_obs[k]
        snap = ObstacleSnapshot(o_pos[k, :j], o_vel[k, :j], o_acc[k, :j], o_rad[k, :j])
        x = states[k]
        if position_layer[k]:
            pc = positions[which[k] % len(positions)]
            weight = pc.settings.position.fallback_cbf_weight if relaxed[k] else None
            qps.append(position_qp(pc, float(times[k]), x, snap, weight))
        else:
            ac = attitudes[which[k] % len(attitudes)]
            qps.append(mapped_attitude_qp(ac, float(times[k]), x, snap, accel[k]))
    return qps


FLIGHTS = [
    ("dynamic15", ["duration=4"]),
    ("dense12", ["duration=4"]),
    ("two_movers", ["duration=4", "controller.position.cbf_slack=separate"]),
    ("crossing", ["duration=4", "controller.position.clf_slack=quadratic"]),
]


def flight_instances(monkeypatch: pytest.MonkeyPatch) -> list[QP]:
    """Every QP both layers solved in a few flights (python engine, DAQP), recorded as
    the controller hands them to its solver."""
    recorded: list[QP] = []

    def recording(name: str) -> Callable[..., Any]:
        inner = buffer_solver(name)

        def solve_held(hess, cost, A, lower, upper, lb, ub, n, m):  # type: ignore[no-untyped-def]
            recorded.append(QP(np.diag(hess[:n]), cost[:n].copy(), A[:m, :n].copy(),
                               lower[:m].copy(), upper[:m].copy(), lb[:n].copy(),
                               ub[:n].copy()))
            return inner(hess, cost, A, lower, upper, lb, ub, n, m)

        return solve_held

    monkeypatch.setattr(hierarchical, "buffer_solver", recording)
    for name, overrides in FLIGHTS:
        result = run(load_scenario(name, [*overrides, "controller.solver=daqp"]),
                     engine="python")
        assert result.engine == "python"
    return recorded


def synthetic_instances(rng: np.random.Generator, count: int) -> list[QP]:
    """Random QPs of 3-4 variables with 0-2 linearly priced slacks (``h = 0``, ``lb = 0``,
    ``f > 0``, relaxing the rows they appear in), one- and two-sided rows, a few equality
    rows and crossed bounds, and bounded variables."""
    n = rng.integers(3, 5, count)
    n_slack = rng.integers(0, 3, count)
    m = rng.integers(1, 40, count)
    h = np.exp(rng.uniform(np.log(0.05), np.log(50.0), (count, 4)))
    f = rng.normal(0.0, 5.0, (count, 4))
    A = rng.normal(0.0, 1.0, (count, 40, 4))
    centre = rng.normal(0.0, 2.0, (count, 40))
    width = 1.0 + rng.exponential(2.0, (count, 40))
    # row kinds: 0 lower, 1 upper, 2 both, 3 equality, 4 crossed
    kind = rng.choice(5, size=(count, 40), p=[0.45, 0.3, 0.23, 0.018, 0.002])
    slack_in_row = rng.uniform(size=(count, 40, 4)) < 0.4
    lbv = rng.uniform(-5.0, 0.0, (count, 4))
    ubv = rng.uniform(0.0, 5.0, (count, 4))
    bounded = rng.uniform(size=(count, 4)) < 0.4
    qps = []
    for k in range(count):
        nk, mk, sk = int(n[k]), int(m[k]), int(n_slack[k])
        hk, fk = h[k, :nk].copy(), f[k, :nk].copy()
        lb = np.where(bounded[k, :nk], lbv[k, :nk], -math.inf)
        ub = np.where(bounded[k, :nk], ubv[k, :nk], math.inf)
        Ak = A[k, :mk, :nk].copy()
        c, w, kd = centre[k, :mk], width[k, :mk], kind[k, :mk]
        sign = np.where(kd == 1, -1.0, 1.0)  # a slack relaxes the row it is in
        for i in range(nk - sk, nk):
            hk[i] = 0.0
            fk[i] = abs(fk[i]) + 0.1
            lb[i], ub[i] = 0.0, math.inf
            Ak[:, i] = np.where(slack_in_row[k, :mk, i], sign * np.abs(Ak[:, i]), 0.0)
        # one-sided rows mostly hold near the origin, two-sided ones bracket it
        lo, hi = 0.3 * c - w, 0.3 * c + w
        lower = np.select([kd == 0, kd == 2, kd == 3, kd == 4], [lo, lo, c, c + 0.1], -math.inf)
        upper = np.select([kd == 1, kd == 2, kd == 3, kd == 4], [hi, hi, c, c], math.inf)
        qps.append(QP(np.diag(hk), fk, Ak, lower, upper, lb, ub))
    return qps


def pack(qps: list[QP]) -> tuple[np.ndarray, ...]:
    """Padded arrays of a list of QPs (diagonal Hessians)."""
    K = len(qps)
    h, f = np.zeros((K, 4)), np.zeros((K, 4))
    A = np.zeros((K, M_MAX, 4))
    lower, upper = np.zeros((K, M_MAX)), np.zeros((K, M_MAX))
    lb, ub = np.zeros((K, 4)), np.zeros((K, 4))
    n, m = np.zeros(K, dtype=np.int64), np.zeros(K, dtype=np.int64)
    for k, qp in enumerate(qps):
        nk, mk = qp.n, qp.m
        assert mk <= M_MAX
        n[k], m[k] = nk, mk
        h[k, :nk] = np.diag(qp.H)
        f[k, :nk] = qp.f
        A[k, :mk, :nk] = qp.A
        lower[k, :mk], upper[k, :mk] = qp.lower, qp.upper
        lb[k, :nk], ub[k, :nk] = qp.lb, qp.ub
    return h, f, A, lower, upper, lb, ub, n, m


DAQP_OVERDETERMINED = -6  # DAQP's exit flag for an overdetermined initial working set


def infeasible_by_lp(qp: QP) -> bool:
    """Whether HiGHS (``scipy.optimize.linprog``) proves the constraints of ``qp``
    inconsistent."""
    from scipy.optimize import linprog

    A_ub, b_ub, A_eq, b_eq = [], [], [], []
    for i in range(qp.m):
        lo, hi = qp.lower[i], qp.upper[i]
        if lo == hi:
            A_eq.append(qp.A[i])
            b_eq.append(lo)
            continue
        if np.isfinite(hi):
            A_ub.append(qp.A[i])
            b_ub.append(hi)
        if np.isfinite(lo):
            A_ub.append(-qp.A[i])
            b_ub.append(-lo)
    bounds = [
        (a if np.isfinite(a) else None, b if np.isfinite(b) else None)
        for a, b in zip(qp.lb, qp.ub, strict=True)
    ]
    res = linprog(
        np.zeros(qp.n), A_ub=np.array(A_ub) if A_ub else None, b_ub=b_ub or None,
        A_eq=np.array(A_eq) if A_eq else None, b_eq=b_eq or None, bounds=bounds,
        method="highs",
    )
    return bool(res.status == 2)


def daqp_tight(qp: QP) -> tuple[np.ndarray, int]:
    """DAQP with its proximal iterations converged tightly (``eta_prox = 1e-12``)."""
    up = np.concatenate([np.minimum(qp.ub, 1e30), np.minimum(qp.upper, 1e30)])
    lo = np.concatenate([np.maximum(qp.lb, -1e30), np.maximum(qp.lower, -1e30)])
    x, _f, flag, _info = daqp.solve(
        np.ascontiguousarray(qp.H), np.ascontiguousarray(qp.f), np.ascontiguousarray(qp.A),
        up, lo, np.zeros(up.shape[0], dtype=np.int32), eps_prox=-1, eta_prox=1e-12,
    )
    return np.asarray(x), int(flag)


def reference(qps: list[QP]) -> dict[str, Any]:
    """The instances, packed, with DAQP's statuses, exit codes and answers."""
    ref = [solve(qp, "daqp") for qp in qps]
    status = np.array([int(r.status) for r in ref])
    codes = np.array([int(r.code) for r in ref])
    x_ref = np.zeros((len(qps), 4))
    for k, r in enumerate(ref):
        if r.status == QPStatus.OPTIMAL:
            x_ref[k, : qps[k].n] = r.x
    return {"qps": qps, "arrays": pack(qps), "status": status, "codes": codes, "x": x_ref}


@pytest.fixture(scope="module")
def instances() -> dict[str, Any]:
    rng = np.random.default_rng(20240611)
    return reference(builder_instances(rng, N_BUILDER) + synthetic_instances(rng, N_SYNTHETIC))


@pytest.fixture(scope="module")
def flown_instances() -> dict[str, Any]:
    with pytest.MonkeyPatch.context() as mp:
        qps = flight_instances(mp)
    return reference(qps)


def scale_of(qp: QP, x: np.ndarray) -> float:
    """``1 + |finite bounds| + |A| |x|``: the size of the rows' values at ``x``."""
    bounds = np.concatenate([qp.lower, qp.upper, qp.lb, qp.ub])
    bounds = bounds[np.isfinite(bounds)]
    b = float(np.max(np.abs(bounds))) if bounds.size else 0.0
    a = float(np.max(np.abs(qp.A))) if qp.A.size else 0.0
    return 1.0 + b + a * float(np.max(np.abs(x)))


def compare_with_daqp(data: dict[str, Any], ptol: float) -> dict[str, Any]:
    """Solve every instance with the compiled solver in one batch; the same status as
    DAQP's and the same answer to ``TOL`` (module docstring: exceptions only where DAQP
    stopped early or gave up, each checked independently). Returns the counts."""
    qps, arrays = data["qps"], data["arrays"]
    status_ref, x_ref, codes = data["status"], data["x"], data["codes"]
    K = len(qps)
    x = np.zeros((K, 4))
    status = np.zeros(K, dtype=np.int64)
    fqp.solve_batch(*arrays, x, status, ptol)
    # every status as DAQP's; but DAQP gives up (FAILED, "overdetermined initial working
    # set") on some synthetic instances with more equality rows than free directions, which
    # we call infeasible: an LP solver (HiGHS) certifies that they are
    gave_up = codes == DAQP_OVERDETERMINED
    assert np.array_equal(status[~gave_up], status_ref[~gave_up])
    assert np.all(status[gave_up] == QPStatus.INFEASIBLE)
    for k in np.flatnonzero(gave_up):
        assert infeasible_by_lp(qps[k]), k
    assert not np.any(status == QPStatus.FAILED)
    ok = status_ref == QPStatus.OPTIMAL
    err = np.max(np.abs(x - x_ref), axis=1) / (1.0 + np.max(np.abs(x_ref), axis=1))
    off = np.flatnonzero(ok & (err > TOL))
    # exact mode: DAQP leaves a row violated by less than its primal tolerance alone (near
    # the goal, on the CLF row); where its answer is that far off the feasible set and ours
    # is on it, ours is the exact optimum: quadprog (another Goldfarb-Idnani code) agrees
    # (the DAQP-compatible mode follows DAQP's rule: no such exception)
    inexact = np.array([
        ptol == 0.0 and 0.0 < qps[k].violation(x_ref[k, : qps[k].n]) <= DAQP_PRIMAL_TOL
        for k in off
    ], dtype=bool)
    assert inexact.sum() <= 0.01 * K, int(inexact.sum())
    for k in off[inexact]:
        qp, xk = qps[k], x[k, : qps[k].n]
        assert qp.violation(xk) <= 1e-9 * scale_of(qp, xk), k
        other = solve(qp, "quadprog")
        assert other.status == QPStatus.OPTIMAL
        np.testing.assert_allclose(xk, other.x, rtol=1e-6, atol=1e-6, err_msg=str(k))
    off = off[~inexact]
    # the few that differ otherwise are instances where DAQP's proximal iterations stopped
    # early (a large slack, which they approach slowly): tightly converged DAQP agrees
    assert off.size <= 2e-4 * K, off.size
    worst_tight = 0.0
    for k in off:
        xt, flag = daqp_tight(qps[k])
        assert flag in (1, 2)
        n = qps[k].n
        e = float(np.max(np.abs(x[k, :n] - xt)) / (1.0 + np.max(np.abs(xt))))
        worst_tight = max(worst_tight, e)
        # and ours is no worse than DAQP's answer
        assert qps[k].objective(x[k, :n]) <= qps[k].objective(x_ref[k, :n]) + 1e-9 * (
            1 + abs(qps[k].objective(x_ref[k, :n]))
        )
    assert worst_tight <= TOL
    # our answers are feasible (to the mode's primal tolerance)
    for k in np.flatnonzero(ok)[:: max(1, int(ok.sum()) // 5000)]:
        qp, xk = qps[k], x[k, : qps[k].n]
        assert qp.violation(xk) <= max(ptol, 1e-9 * scale_of(qp, xk))
    return {
        "K": K, "infeasible": int(np.sum(status == QPStatus.INFEASIBLE)),
        "gave_up": int(gave_up.sum()), "optimal": int(ok.sum()), "off": int(off.size),
        "inexact": int(inexact.sum()),
        "worst": float(err[ok & (err <= TOL)].max()), "worst_tight": worst_tight,
    }


def report(label: str, c: dict[str, Any]) -> str:
    return (
        f"\n[compiled QP, {label}] {c['K']} instances ({c['infeasible']} infeasible, "
        f"{c['gave_up']} of them where DAQP gave up): same status on all others; "
        f"max |x - x_daqp| / (1 + |x_daqp|) = {c['worst']:.1e} on "
        f"{c['optimal'] - c['off'] - c['inexact']}, {c['off']} where DAQP stopped early "
        f"(vs converged DAQP: {c['worst_tight']:.1e}), {c['inexact']} where DAQP's answer "
        "violates a row by less than its primal tolerance (ours = quadprog's)"
    )


@MODES
def test_solver_agrees_with_daqp_on_random_instances(
    instances: dict[str, Any], ptol: float, capsys: pytest.CaptureFixture[str]
) -> None:
    assert len(instances["qps"]) == N_BUILDER + N_SYNTHETIC
    counts = compare_with_daqp(instances, ptol)
    # a real share of infeasible instances (hard barriers, crossed and equality rows)
    assert counts["infeasible"] > 0.005 * counts["K"], counts
    assert counts["optimal"] > 0.8 * counts["K"], counts
    with capsys.disabled():
        print(report("exact" if ptol == 0 else "DAQP-compatible", counts))


@MODES
def test_solver_agrees_with_daqp_on_the_qps_of_flights(
    flown_instances: dict[str, Any], ptol: float, capsys: pytest.CaptureFixture[str]
) -> None:
    qps = flown_instances["qps"]
    assert len(qps) > 10_000
    assert {qp.n for qp in qps} == {3, 4}  # both layers, the separate slack among them
    assert max(qp.m for qp in qps) > 10  # barrier rows in them
    counts = compare_with_daqp(flown_instances, ptol)
    assert counts["optimal"] == len(qps)  # the flights solved every QP
    with capsys.disabled():
        print(report(f"flights, {'exact' if ptol == 0 else 'DAQP-compatible'}", counts))


def test_python_wrapper_matches_batch_and_reports_statuses() -> None:
    H = np.diag([2.0, 2.0, 0.0])
    f = np.array([0.0, 0.0, 10.0])
    A = np.array([[1.0, 2.0, -1.0], [1.0, 1.0, 0.0]])
    qp = QP(H, f, A, np.array([-np.inf, 1.0]), np.array([-3.0, np.inf]),
            np.array([-np.inf, -9.81, 0.0]), np.array([np.inf, 20.0, np.inf]))
    res = fqp.solve(qp)
    assert res.status == QPStatus.OPTIMAL
    np.testing.assert_allclose(res.x, solve(qp, "daqp").x, atol=1e-12)
    # crossed bounds and an empty intersection of two rows are infeasible
    crossed = QP(np.eye(3), np.zeros(3), A, np.array([1.0, 1.0]), np.array([0.0, 2.0]),
                 np.full(3, -np.inf), np.full(3, np.inf))
    assert fqp.solve(crossed).status == QPStatus.INFEASIBLE
    clash = QP(np.eye(3), np.zeros(3), np.array([[1.0, 0, 0], [-1.0, 0, 0]]),
               np.array([1.0, 0.0]), np.array([np.inf, np.inf]),
               np.full(3, -np.inf), np.full(3, np.inf))
    assert fqp.solve(clash).status == QPStatus.INFEASIBLE
    # non-finite data is a failed solve, a dense Hessian is refused
    bad = QP(np.eye(3), np.array([np.nan, 0, 0]), A, np.array([-1.0, -1.0]),
             np.array([1.0, 1.0]), np.full(3, -np.inf), np.full(3, np.inf))
    assert fqp.solve(bad).status == QPStatus.FAILED
    dense = QP(np.ones((3, 3)) + np.eye(3), np.zeros(3), A, np.array([-1.0, -1.0]),
               np.array([1.0, 1.0]), np.full(3, -np.inf), np.full(3, np.inf))
    with pytest.raises(QuadcbfError, match="diagonal"):
        fqp.solve(dense)


def test_daqp_compatible_mode_leaves_tiny_violations_as_daqp_does() -> None:
    """DAQP does not add a row violated by less than its primal tolerance (1e-6): near the
    goal it returns a = 0 although the CLF row is short by 5e-7. The DAQP-compatible mode
    does the same; the exact mode solves the QP exactly."""
    L = np.array([-2.5141461e-02, -2.2381166e-05])
    qp = QP(np.diag([2.0, 2.0, 0.0]), np.array([0.0, 0.0, 10.0]),
            np.array([[L[0], L[1], -1.0]]), np.array([-np.inf]), np.array([-5.452e-7]),
            np.array([-np.inf, -9.81, 0.0]), np.array([np.inf, 20.0, np.inf]))
    x_daqp = solve(qp, "daqp").x
    np.testing.assert_array_equal(x_daqp, np.zeros(3))
    np.testing.assert_allclose(fqp.solve(qp, DAQP_PRIMAL_TOL).x, x_daqp, atol=1e-15)
    exact = fqp.solve(qp, 0.0).x
    # exact: the CLF row holds with equality, a = c L / |L|²
    np.testing.assert_allclose(exact[:2], -5.452e-7 * L / (L @ L), rtol=1e-9)


# --- starting from a working set (solve_qp_from, kernels/warm.py) -------------------------


@njit  # not cached: numba would keep the solver compiled into it after the solver changes
def _solve_all(hess, f, A, lower, upper, lb, ub, n, m, ptol, starts, carry, x, status, duals,
               settled):  # type: ignore[no-untyped-def]
    """Solve every instance in order: ``starts`` None-like (``starts.shape[0] == 0``): the
    search alone (``solve_qp``); else from ``starts[k]``, or, with ``carry``, from the set
    the last instance with the same number of variables ended on. Fills the answers, the
    statuses, the multipliers and whether the start settled the solve."""
    fw = np.zeros(fqp.float_workspace_size(A.shape[1]))
    iw = np.zeros(fqp.int_workspace_size(A.shape[1]), dtype=np.int64)
    carried = np.zeros((fqp.N_MAX + 1, fqp.START_SIZE))
    for k in range(hess.shape[0]):
        if starts.shape[0] == 0:
            status[k] = fqp.solve_qp(hess[k], f[k], A[k], lower[k], upper[k], lb[k], ub[k], n[k],
                                     m[k], x[k], fw, iw, ptol)
        else:
            start = carried[n[k]] if carry else starts[k]
            status[k] = fqp.solve_qp_from(hess[k], f[k], A[k], lower[k], upper[k], lb[k], ub[k],
                                          n[k], m[k], x[k], fw, iw, ptol, start)
        settled[k] = iw[fqp.INT_WORK_FROM_START]
        fqp.multipliers(n[k], m[k], fw, iw, duals[k])


def _answers(arrays: tuple[np.ndarray, ...], ptol: float, starts: np.ndarray,
             carry: bool = False) -> tuple[np.ndarray, ...]:
    K = arrays[0].shape[0]
    x, duals = np.zeros((K, 4)), np.zeros((K, 4 + M_MAX))
    status, settled = np.zeros(K, dtype=np.int64), np.zeros(K, dtype=np.int64)
    _solve_all(*arrays, ptol, starts, carry, x, status, duals, settled)
    return x, status, duals, settled


NO_START = np.zeros((0, fqp.START_SIZE))


@MODES
def test_a_start_set_changes_no_bit_of_a_flights_answers(
    flown_instances: dict[str, Any], ptol: float, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every QP of the recorded flights, solved in flight order from the set the last
    solve of the same size ended on (as the control step does), gives the answer, status
    and multipliers of the search alone, bit for bit; and the start settled most solves
    (the fast path was taken: counted)."""
    arrays = flown_instances["arrays"]
    x0, s0, d0, _ = _answers(arrays, ptol, NO_START)
    x1, s1, d1, settled = _answers(arrays, ptol, np.zeros((1, fqp.START_SIZE)), carry=True)
    np.testing.assert_array_equal(s1, s0)
    np.testing.assert_array_equal(x1, x0)
    np.testing.assert_array_equal(d1, d0)
    assert settled.mean() > 0.5, settled.mean()
    with capsys.disabled():
        print(f"\n[start sets, flights, {'exact' if ptol == 0 else 'DAQP-compatible'}] "
              f"{settled.sum()} of {settled.size} solves settled by the last set; "
              "every answer, status and multiplier the same bit for bit")


@MODES
def test_a_wrong_start_set_is_never_taken(instances: dict[str, Any], ptol: float) -> None:
    """On the random instances: a start of random constraints, the answer's own set with one
    constraint swapped, or the answer's own set; every answer is the search's, bit for bit
    (a wrong set is never taken), and the answer's own set settles most of the solves whose
    search ends on it strictly (so the check is not vacuous)."""
    arrays = instances["arrays"]
    n, m = arrays[7], arrays[8]
    K = n.shape[0]
    x0, s0, d0, _ = _answers(arrays, ptol, NO_START)
    own = np.zeros((K, fqp.START_SIZE))
    _, _, _, _ = _answers(arrays, ptol, own)  # each start becomes the set its solve ended on
    rng = np.random.default_rng(7)
    starts = own.copy()
    kind = rng.integers(0, 3, K)  # 0 random, 1 own with one swapped, 2 own
    for k in range(K):
        q = int(own[k, 0])
        if kind[k] == 0 or q == 0:
            size = int(rng.integers(1, n[k] + 1))
            numbers = rng.choice(n[k] + m[k], size=size, replace=False)
            starts[k, 0] = size
            starts[k, 1 : 1 + size] = 2 * numbers + rng.integers(0, 2, size)
        elif kind[k] == 1:
            swapped = 2 * rng.integers(0, n[k] + m[k]) + rng.integers(0, 2)
            starts[k, 1 + rng.integers(0, q)] = swapped
    x1, s1, d1, settled = _answers(arrays, ptol, starts)
    np.testing.assert_array_equal(s1, s0)
    np.testing.assert_array_equal(x1, x0)
    np.testing.assert_array_equal(d1, d0)
    own_settled = settled[(kind == 2) & (own[:, 0] > 0)]
    assert own_settled.mean() > 0.3, own_settled.mean()


@njit  # not cached (see _solve_all)
def _both_kkt(hess, f, A, lower, upper, lb, ub, n, m, ptol, reduced, full, applies):  # type: ignore[no-untyped-def]
    """The polish's two KKT solves on the set each instance's search ended on."""
    fw = np.zeros(fqp.float_workspace_size(A.shape[1]))
    iw = np.zeros(fqp.int_workspace_size(A.shape[1]), dtype=np.int64)
    x = np.zeros(4)
    for k in range(hess.shape[0]):
        if fqp.solve_qp(hess[k], f[k], A[k], lower[k], upper[k], lb[k], ub[k], n[k], m[k], x,
                        fw, iw, ptol) != 0:
            continue
        q = iw[fqp.INT_WORK_Q]
        mark = iw[fqp._INT_WORK_FIXED : fqp._INT_WORK_FIXED + n[k]]
        applies[k] = fqp._fixes_slacks(n[k], hess[k], mark) and fqp._reduced_kkt(
            n[k], hess[k], f[k], A[k], lower[k], upper[k], lb[k], ub[k], q, fw, iw, reduced[k]
        )
        fqp._full_kkt(n[k], hess[k], f[k], A[k], lower[k], upper[k], lb[k], ub[k], q, fw, iw,
                      full[k])


def test_the_reduced_kkt_solve_is_the_whole_kkt_solve(instances: dict[str, Any]) -> None:
    """Where every slack is held at a bound, the polish solves the KKT system by the Schur
    complement of the set's rows (``_reduced_kkt``); on the random instances it agrees with
    Gaussian elimination on the whole system (``_full_kkt``), answer and multipliers."""
    arrays = instances["arrays"]
    K = arrays[0].shape[0]
    reduced, full = np.zeros((K, 8)), np.zeros((K, 8))
    applies = np.zeros(K, dtype=np.bool_)
    _both_kkt(*arrays, DAQP_PRIMAL_TOL, reduced, full, applies)
    assert applies.sum() > 0.3 * K, applies.sum()
    err = np.max(np.abs(reduced - full), axis=1) / (1.0 + np.max(np.abs(full), axis=1))
    assert np.max(err[applies]) < 1e-9, np.max(err[applies])


def _search_alone(name: str) -> Callable[..., Any]:
    """A buffer solver (the python engine's hook) running the compiled solver's search
    alone, in the mode the control step uses."""

    def solve_held(hess, cost, A, lower, upper, lb, ub, n, m):  # type: ignore[no-untyped-def]
        float_work, int_work = fqp.make_workspace(m)
        x, duals = np.zeros(n), np.zeros(n + m)
        code = fqp.solve_qp(hess, cost, A, lower, upper, lb, ub, n, m, x, float_work, int_work,
                            DAQP_PRIMAL_TOL)
        fqp.multipliers(n, m, float_work, int_work, duals)
        return x, QPStatus(int(code)), duals

    return solve_held


@pytest.mark.parametrize("name, overrides, relaxes", [
    ("dynamic15", ["seed=2", "duration=5"], True),  # the attitude layer relaxes from 4.3 s
    ("dense12", ["duration=3"], False),
])
def test_a_flight_with_start_sets_is_the_flight_of_the_search_alone(
    name: str, overrides: list[str], relaxes: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The compiled engine (every solve from its QP's last working set, ``kernels/warm.py``)
    flies the flight the python engine flies through the kernels' state machine with the
    solver's search alone on every QP: every log column the same bit for bit, but the
    timings and ``near_rows`` (the near set's size, which only the compiled step computes;
    these fields are too small for one)."""
    from quadcbf.results.log import TIMING_COLUMNS

    monkeypatch.setattr(hierarchical, "buffer_solver", _search_alone)
    base = ["planner.kind=none", *overrides]
    started = run(load_scenario(name, base), engine="compiled")
    searched = run(load_scenario(name, [*base, "controller.solver=daqp"]), engine="python")
    assert started.engine == "compiled" and searched.engine == "python"
    assert len(started.log) == len(searched.log) > 2000
    assert started.simulation.outcome == searched.simulation.outcome
    # the re-weighted attitude QPs (their own start sets) are flown too, where meant
    assert bool(np.any(started.log["relax_o"] > 0)) == relaxes
    for column in started.log.columns:
        if column in TIMING_COLUMNS or column == "near_rows":
            continue
        np.testing.assert_array_equal(started.log[column], searched.log[column], err_msg=column)


def test_a_start_set_the_search_would_not_end_on_is_not_taken() -> None:
    """The DAQP-compatible search leaves a row violated by less than its primal tolerance
    alone (the CLF row short by 5e-7 near the goal: ``a = 0``). The exact answer's set,
    with that row in it, passes the polish (it is the exact optimum), but the search would
    not end on it: as a start it must not be taken, and the answer stays the search's.
    In the exact mode the same set is the search's own and settles the solve."""
    L = np.array([-2.5141461e-02, -2.2381166e-05])
    qp = QP(np.diag([2.0, 2.0, 0.0]), np.array([0.0, 0.0, 10.0]),
            np.array([[L[0], L[1], -1.0]]), np.array([-np.inf]), np.array([-5.452e-7]),
            np.array([-np.inf, -9.81, 0.0]), np.array([np.inf, 20.0, np.inf]))
    arrays = pack([qp])
    exact_set = np.zeros((1, fqp.START_SIZE))
    x_exact, _, _, _ = _answers(arrays, 0.0, exact_set)  # the start becomes its set
    assert exact_set[0, 0] == 2  # the slack's bound and the CLF row
    for ptol, taken in ((DAQP_PRIMAL_TOL, 0), (0.0, 1)):
        x0, s0, d0, _ = _answers(arrays, ptol, NO_START)
        x1, s1, d1, settled = _answers(arrays, ptol, exact_set.copy())
        np.testing.assert_array_equal(s1, s0)
        np.testing.assert_array_equal(x1, x0)
        np.testing.assert_array_equal(d1, d0)
        assert settled[0] == taken, ptol
    np.testing.assert_array_equal(_answers(arrays, DAQP_PRIMAL_TOL, NO_START)[0][0, :3], 0.0)
    assert x_exact[0, 0] != 0.0
