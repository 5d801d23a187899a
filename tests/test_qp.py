"""The QP layer: the compiled solver (``goldfarb-idnani``) and quadprog against DAQP (the
oracle) on thousands of the layers' own QPs, taken from the kernels' buffers and held row for
row to the readable NumPy QPs of ``tests/oracle/qp.py``; infeasibility reporting, and the
position layer's fallbacks."""

from __future__ import annotations

import math
import warnings
import zlib
from collections.abc import Iterator

import numpy as np
import pytest
from scipy.optimize import linprog

from kernel_buffers import assert_same_qp
from kernel_buffers import attitude_qp
from kernel_buffers import position_qp
from oracle.qp import AttitudeQP
from oracle.qp import PositionQP
from oracle.qp import reference_state
from quadcbf.controllers import Fallback
from quadcbf.controllers import HierarchicalController
from quadcbf.controllers import SetPoint
from quadcbf.controllers import StraightLine
from quadcbf.controllers.reference import BuiltinReference
from quadcbf.errors import QuadcbfError
from quadcbf.qp import COMPILED
from quadcbf.qp import QP
from quadcbf.qp import QPStatus
from quadcbf.qp import available_backends
from quadcbf.qp import solve
from quadcbf.settings import AttitudeSettings
from quadcbf.settings import ControllerSettings
from quadcbf.settings import PositionSettings
from quadcbf.settings import VehicleParams
from quadcbf.world import Arena
from quadcbf.world import ObstacleSnapshot

INF = math.inf
N_INSTANCES = 1000  # feasible instances compared per setting
ORACLE = "daqp"
CHECKED = (COMPILED, "quadprog")  # compared with the oracle on every instance
#: instances a comparison may find where the oracle itself fails (each judged by an LP)
ORACLE_FAILURES_ALLOWED = 2
CLARABEL = "qpsolvers:clarabel"
HAS_CLARABEL = CLARABEL in available_backends()
VEHICLES = [VehicleParams(), VehicleParams(thrust_to_weight=None)]

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")  # qpsolvers' conversions


# ----------------------------------------------------------------------------------------
# random instances: the kernels' QPs, checked against the NumPy oracle as they are drawn


def random_state(rng: np.random.Generator) -> np.ndarray:
    return np.array(
        [
            rng.uniform(0.2, 9.8), rng.normal(0, 2), rng.uniform(0.2, 9.8), rng.normal(0, 2),
            rng.uniform(-0.8, 0.8), rng.normal(0, 5),
        ]
    )


def random_snapshot(rng: np.random.Generator) -> ObstacleSnapshot:
    n = int(rng.integers(1, 21))
    return ObstacleSnapshot(
        rng.uniform(0, 10, (n, 2)),
        rng.normal(0, 1.5, (n, 2)) * (rng.random((n, 1)) < 0.7),  # some static
        rng.normal(0, 2, (n, 2)) * (rng.random((n, 1)) < 0.5),
        rng.uniform(0.1, 1.0, n),
    )


def random_reference(rng: np.random.Generator) -> BuiltinReference:
    if rng.random() < 0.5:
        return SetPoint(rng.uniform(1, 9, 2))
    return StraightLine(rng.uniform(1, 9, 2), rng.uniform(1, 9, 2), speed=rng.uniform(0.2, 3.0))


def oracle_reference(ref: BuiltinReference, t: float):  # type: ignore[no-untyped-def]
    law = ref.law
    start = None if law.start is None else np.array(law.start)
    return reference_state(np.array(law.goal), start, law.speed, t)


def p_v(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.array([x[0], x[2]]), np.array([x[1], x[3]])


def position_pair(
    rng: np.random.Generator, settings: PositionSettings, vehicle: VehicleParams,
    arena: Arena | None, weight: float | None,
) -> tuple[QP, QP]:
    """The kernel's position QP at a random state (``weight``: the relaxed QP with a
    separate barrier slack of that weight) and the oracle's."""
    ref = random_reference(rng)
    ctrl = HierarchicalController(ControllerSettings(position=settings), vehicle, ref, arena)
    x, snap, t = random_state(rng), random_snapshot(rng), float(rng.uniform(0, 5))
    kernel_qp = position_qp(ctrl, t, x, snap, weight)
    layer = PositionQP(settings, vehicle, arena)
    if weight is None and settings.cbf_slack == "separate":  # the configured separate slack
        weight_oracle: float | None = settings.cbf_slack_weight
    else:
        weight_oracle = weight
    oracle_qp, _V = layer.build_qp(oracle_reference(ref, t), x, layer.barriers(*p_v(x), snap),
                                   weight_oracle)
    return kernel_qp, oracle_qp


def position_qps(rng: np.random.Generator, settings: PositionSettings) -> Iterator[QP]:
    """Endless stream of position-level QPs from the kernels' buffers (each one checked
    against the oracle's)."""
    settings = settings.model_copy(update={"selection": False})  # every row in the QP
    while True:
        vehicle = VEHICLES[int(rng.integers(len(VEHICLES)))]
        weight = None if rng.random() < 0.7 else float(rng.choice([1e4, 1e6]))
        kernel_qp, oracle_qp = position_pair(rng, settings, vehicle, Arena(), weight)
        assert_same_qp(kernel_qp, oracle_qp)
        yield kernel_qp


def attitude_pair(
    rng: np.random.Generator, settings: AttitudeSettings, vehicle: VehicleParams,
    position: PositionSettings | None = None,
) -> tuple[QP, QP]:
    """The kernel's attitude QP at a random state, desired thrust and roll, and the
    oracle's."""
    position = position if position is not None else PositionSettings(selection=False)
    ctrl = HierarchicalController(
        ControllerSettings(position=position, attitude=settings), vehicle,
        SetPoint(np.zeros(2)), Arena(),
    )
    x, snap = random_state(rng), random_snapshot(rng)
    u1d = float(rng.uniform(0.0, 1.2 * 2.5 * vehicle.mass * vehicle.gravity))
    phi_d = float(rng.uniform(-1.0, 1.0))
    kernel_qp = attitude_qp(ctrl, 0.0, x, snap, u1d, phi_d)
    barriers = PositionQP(position, vehicle, Arena()).barriers(*p_v(x), snap)
    oracle_qp, _V = AttitudeQP(settings, vehicle).build_qp(x, u1d, phi_d, barriers)
    return kernel_qp, oracle_qp


def attitude_qps(rng: np.random.Generator) -> Iterator[QP]:
    """Endless stream of attitude-level QPs from the kernels' buffers (each one checked
    against the oracle's); 15% without the barrier rows."""
    layers = [
        (v, AttitudeSettings(obstacle_barrier=bool(o), **extra))
        for v in VEHICLES
        for o in (True, False)
        for extra in ({}, {"tilt_barrier": False, "max_tilt": 0.5})
    ]
    while True:
        with_rows = rng.random() < 0.85
        pick = [k for k, (_v, s) in enumerate(layers) if s.obstacle_barrier == with_rows]
        vehicle, settings = layers[pick[int(rng.integers(len(pick)))]]
        kernel_qp, oracle_qp = attitude_pair(rng, settings, vehicle)
        assert_same_qp(kernel_qp, oracle_qp)
        yield kernel_qp


POSITION_VARIANTS = [
    PositionSettings(selection=False, clf_slack=clf, cbf_slack=cbf, obstacle_barrier=mode,
                     wall_barrier=walls)
    for clf in ("linear", "quadratic")
    for cbf in ("none", "shared", "separate")
    for mode in ("time_varying", "time_invariant", "none")
    for walls in (True, False)
]


@pytest.mark.parametrize("settings", POSITION_VARIANTS, ids=lambda s: (
    f"{s.clf_slack}-{s.cbf_slack}-{s.obstacle_barrier}-{'walls' if s.wall_barrier else 'open'}"
))
def test_kernel_position_qp_is_the_oracle_qp(settings: PositionSettings) -> None:
    rng = np.random.default_rng(zlib.crc32(settings.model_dump_json().encode()))
    for k in range(40):
        vehicle = VEHICLES[k % 2]
        arena = Arena() if k % 5 else None  # no arena: no wall rows
        weight = None if k % 3 else settings.fallback_cbf_weight  # and the relaxed QP
        kernel_qp, oracle_qp = position_pair(rng, settings, vehicle, arena, weight)
        assert_same_qp(kernel_qp, oracle_qp)
    # the oracle comparison can fail: one changed entry is seen
    oracle_qp.upper[0] *= 1.0 + 1e-9
    with pytest.raises(AssertionError):
        assert_same_qp(kernel_qp, oracle_qp)


@pytest.mark.parametrize("tilt", [True, False])
@pytest.mark.parametrize("obstacles", [True, False])
@pytest.mark.parametrize("mode", ["time_varying", "time_invariant"])
def test_kernel_attitude_qp_is_the_oracle_qp(tilt: bool, obstacles: bool, mode: str) -> None:
    rng = np.random.default_rng(11 + 2 * tilt + obstacles)
    settings = AttitudeSettings(obstacle_barrier=obstacles, tilt_barrier=tilt,
                                moment_weight=0.3, max_tilt=0.6)
    position = PositionSettings(selection=False, obstacle_barrier=mode)  # type: ignore[arg-type]
    for k in range(40):
        kernel_qp, oracle_qp = attitude_pair(rng, settings, VEHICLES[k % 2], position)
        assert_same_qp(kernel_qp, oracle_qp)


def rhs_scale(qp: QP) -> float:
    vals = np.concatenate([qp.lower, qp.upper, qp.lb, qp.ub])
    vals = vals[np.isfinite(vals)]
    return 1.0 + float(np.max(np.abs(vals))) if vals.size else 1.0


def certainly_infeasible(qp: QP) -> bool:
    """An independent verdict: HiGHS's LP feasibility problem on the same constraints."""
    rows, rhs = [], []
    for i in range(qp.m):
        if np.isfinite(qp.upper[i]):
            rows.append(qp.A[i])
            rhs.append(qp.upper[i])
        if np.isfinite(qp.lower[i]):
            rows.append(-qp.A[i])
            rhs.append(-qp.lower[i])
    bounds = [
        (lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None)
        for lo, hi in zip(qp.lb, qp.ub, strict=True)
    ]
    res = linprog(np.zeros(qp.n), A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds,
                  method="highs")
    return res.status == 2


def compare_backends(qps: Iterator[QP], n_feasible: int) -> dict[str, int]:
    """Solve until ``n_feasible`` instances are feasible for the oracle (DAQP); the
    compiled solver and quadprog must agree with it on every one."""
    counts = {"feasible": 0, "infeasible": 0, "semidefinite": 0, "clarabel_compared": 0,
              "clarabel_unsolved": 0, "lp_checked": 0, "oracle_failed": 0}
    while counts["feasible"] < n_feasible:
        qp = next(qps)
        oracle = solve(qp, ORACLE)
        results = {name: solve(qp, name) for name in CHECKED}
        if oracle.status == QPStatus.FAILED:
            # DAQP gives up (code -2) on one infeasible instance of the linear setting on
            # a CPU without AVX-512 (the generated instances differ in their last bits
            # between CPUs); HiGHS's LP judges it instead, and it must stay rare
            counts["oracle_failed"] += 1
            assert counts["oracle_failed"] <= ORACLE_FAILURES_ALLOWED, oracle.message
            assert certainly_infeasible(qp), "DAQP failed on a feasible instance"
            for name, result in results.items():
                assert result.status == QPStatus.INFEASIBLE, (name, result.status, result.x)
            continue
        if oracle.status == QPStatus.INFEASIBLE:
            counts["infeasible"] += 1
            for name, result in results.items():
                assert result.status == QPStatus.INFEASIBLE, (name, result.status, result.x)
            if counts["lp_checked"] < 40:  # spot-check the oracle itself
                assert certainly_infeasible(qp)
                counts["lp_checked"] += 1
            continue
        counts["feasible"] += 1
        scale = rhs_scale(qp)
        assert qp.violation(oracle.x) <= 1e-7 * scale
        f_o = qp.objective(oracle.x)
        for name, result in results.items():
            assert result.status == QPStatus.OPTIMAL, (name, result.status)
            assert qp.violation(result.x) <= 1e-7 * scale, name
            assert qp.objective(result.x) == pytest.approx(f_o, rel=1e-6, abs=1e-9), name
            # solutions, per component relative to its size (slacks can be ~1e5); quadprog's
            # 1e-9 regulariser on zero diagonal entries moves its answer by far less than this
            np.testing.assert_allclose(result.x, oracle.x, rtol=1e-5, atol=1e-5, err_msg=name)
        if np.min(np.diag(qp.H)) <= 0.0:
            counts["semidefinite"] += 1
            if HAS_CLARABEL:
                ref = solve(qp, CLARABEL)
                if ref.status != QPStatus.OPTIMAL:
                    counts["clarabel_unsolved"] += 1
                    continue
                counts["clarabel_compared"] += 1
                # the semidefinite problem itself, unregularised. Only objectives are
                # compared: with its default tolerances Clarabel's x is off by 1e-4..1e-1 on
                # these (flat) problems while its objective is accurate to ~1e-7
                f_c = qp.objective(ref.x)
                assert f_o == pytest.approx(f_c, rel=1e-6, abs=1e-8)
    return counts


@pytest.mark.parametrize(
    "settings",
    [
        PositionSettings(clf_slack="linear"),
        PositionSettings(clf_slack="quadratic"),
        PositionSettings(clf_slack="linear", cbf_slack="shared", max_tilt=0.3),
    ],
    ids=["linear", "quadratic", "linear-shared"],
)
def test_backends_match_the_oracle_on_position_qps(settings: PositionSettings) -> None:
    rng = np.random.default_rng(2024)
    counts = compare_backends(position_qps(rng, settings), N_INSTANCES)
    if settings.cbf_slack == "shared":
        assert counts["infeasible"] == 0  # the CLF's slack relaxes every barrier row too
    else:
        assert counts["infeasible"] > 50  # the hard-CBF instances include infeasible ones
    if settings.clf_slack == "linear":
        assert counts["semidefinite"] == N_INSTANCES
    else:
        assert 0 < counts["semidefinite"] < N_INSTANCES  # only with a linear CBF slack
    if HAS_CLARABEL:
        assert counts["clarabel_unsolved"] <= 0.1 * counts["semidefinite"], counts


def test_backends_match_the_oracle_on_attitude_qps() -> None:
    rng = np.random.default_rng(7)
    counts = compare_backends(attitude_qps(rng), N_INSTANCES)
    assert counts["infeasible"] == 0  # every row but the rotor limits is soft
    assert counts["semidefinite"] == N_INSTANCES
    if HAS_CLARABEL:
        assert counts["clarabel_unsolved"] <= 0.1 * N_INSTANCES, counts


# ----------------------------------------------------------------------------------------
# infeasible and malformed problems


def _one_var(lb: float, ub: float, rows: list[tuple[float, float, float]], H: float = 2.0) -> QP:
    A = np.array([[r[0]] for r in rows]).reshape(len(rows), 1)
    return QP(
        np.array([[H]]), np.array([1.0]), A,
        np.array([r[1] for r in rows]), np.array([r[2] for r in rows]),
        np.array([lb]), np.array([ub]),
    )


INFEASIBLE = {
    # x >= 1 and x <= 0 in every way the QP can say it
    "rows": _one_var(-INF, INF, [(1.0, 1.0, INF), (1.0, -INF, 0.0)]),
    "bound_and_row": _one_var(1.0, INF, [(1.0, -INF, 0.0)]),
    "row_interval_empty": _one_var(-INF, INF, [(1.0, 1.0, 0.0)]),
    "two_vars_semidefinite": QP(
        np.diag([2.0, 0.0]), np.array([0.0, 1.0]),
        np.array([[1.0, 1.0], [1.0, -1.0], [0.0, 1.0]]),
        np.array([3.0, -INF, -INF]), np.array([INF, 0.0, 1.0]),
        np.array([-INF, 0.0]), np.array([INF, INF]),
    ),  # x + s >= 3, x <= s, s <= 1: x <= 1, so x + s <= 2
}
BOUNDS_CROSSED = _one_var(1.0, 0.0, [])  # lb > ub, no rows at all



@pytest.mark.parametrize("backend", available_backends())
@pytest.mark.parametrize("name", sorted(INFEASIBLE))
def test_infeasible_qp_is_reported_never_raised(backend: str, name: str) -> None:
    qp = INFEASIBLE[name]
    assert certainly_infeasible(qp)
    if backend == "qpsolvers:quadprog" and np.min(np.diag(qp.H)) <= 0:
        pytest.skip("quadprog through qpsolvers refuses a semidefinite H (not regularised)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = solve(qp, backend)
    if backend.startswith("qpsolvers:"):
        # qpsolvers only says that nothing was found; INFEASIBLE needs the solver's own
        # certificate, which not every backend leaves: never OPTIMAL, never a raise
        assert result.status in (QPStatus.INFEASIBLE, QPStatus.FAILED), result.status
    else:
        assert result.status == QPStatus.INFEASIBLE, (result.status, result.message)


@pytest.mark.parametrize("backend", available_backends())
def test_crossed_bounds_are_infeasible(backend: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = solve(BOUNDS_CROSSED, backend)
    assert result.status == QPStatus.INFEASIBLE, (result.status, result.message)


def feasible_point(qp: QP) -> np.ndarray:
    """A point the attitude QP certainly admits: no thrust, no moment, huge slacks."""
    x = np.array([0.0, 0.0, 0.0, 0.0])
    x[2] = max(0.0, float(qp.A[0, 1:] @ np.zeros(3)) - qp.upper[0])  # CLF row: -δ <= c
    rows = np.isfinite(qp.lower) & (qp.A[:, 3] != 0.0)
    x[3] = max(0.0, float(np.max(qp.lower[rows], initial=0.0)))
    return x


@pytest.mark.skipif(not HAS_CLARABEL, reason="clarabel not installed")
def test_clarabel_never_calls_a_feasible_qp_infeasible() -> None:
    rng = np.random.default_rng(7)
    qps = attitude_qps(rng)
    wrong = 0
    for _ in range(300):
        qp = next(qps)
        assert qp.violation(feasible_point(qp)) == 0.0
        if solve(qp, CLARABEL).status == QPStatus.INFEASIBLE:
            wrong += 1
    assert wrong == 0, f"{wrong} of 300 feasible attitude QPs reported INFEASIBLE"


@pytest.mark.parametrize(
    "backend",
    [
        COMPILED,
        "daqp",
        "quadprog",
        *([CLARABEL] if HAS_CLARABEL else []),
    ],
)
def test_reported_objective_is_the_objective_at_x(backend: str) -> None:
    qps = position_qps(np.random.default_rng(2024), PositionSettings(clf_slack="linear"))
    worst = 0.0
    for _ in range(600):
        qp = next(qps)
        r = solve(qp, backend)
        if r.status == QPStatus.OPTIMAL:
            f = qp.objective(r.x)
            worst = max(worst, abs(r.objective - f) / (1.0 + abs(f)))
    assert worst <= 1e-9


def _noncontiguous(a: np.ndarray) -> np.ndarray:
    """The same values as ``a``, as a strided view into a larger buffer."""
    big = np.zeros(tuple(2 * k for k in a.shape))
    view = big[tuple(slice(None, None, 2) for _ in a.shape)]
    view[...] = a
    assert not view.flags["C_CONTIGUOUS"]
    return view


@pytest.mark.parametrize(
    "backend",
    [
        COMPILED,
        "daqp",
        "quadprog",
    ],
)
def test_strided_arrays_give_the_same_answer(backend: str) -> None:
    rng = np.random.default_rng(31)
    for _ in range(50):
        M = rng.normal(size=(3, 3))
        H = M @ M.T + np.eye(3)
        if backend == COMPILED:  # it takes diagonal Hessians only
            H = np.diag(np.diag(H))
        f, A, upper = rng.normal(size=3), rng.normal(size=(4, 3)), rng.uniform(0, 1, 4)
        dense = QP(H, f, A, np.full(4, -INF), upper, np.full(3, -INF), np.full(3, INF))
        strided = QP(
            _noncontiguous(H), _noncontiguous(f), _noncontiguous(A), np.full(4, -INF), upper,
            np.full(3, -INF), np.full(3, INF),
        )
        a, b = solve(dense, backend), solve(strided, backend)
        assert a.status == b.status == QPStatus.OPTIMAL
        np.testing.assert_allclose(b.x, a.x, rtol=1e-9, atol=1e-9)


def test_unknown_backend_raises_quadcbf_error() -> None:
    qp = _one_var(-INF, INF, [])
    for name in ("nope", "DAQP", "qpsolvers:nope", ""):
        with pytest.raises(QuadcbfError):
            solve(qp, name)
    assert solve(qp, "daqp").x[0] == pytest.approx(-0.5)  # min x² + x
    # an unknown name is refused when the controller is made (which solvers exist depends
    # on the machine, not the data), naming the field
    settings = ControllerSettings(solver="no-such-solver")
    with pytest.raises(QuadcbfError, match=r"solver: unknown QP backend 'no-such-solver'"):
        HierarchicalController(settings, VehicleParams(), SetPoint(np.zeros(2)), Arena())


# ----------------------------------------------------------------------------------------
# the position layer's fallbacks


def _cornered():
    """Inside an obstacle that closes in at 1 m/s, with 3° of tilt to escape sideways:
    the hard CBF row asks for a_y <= -2.5 m/s², the tilt bound allows |a_y| <= ~1.3."""
    settings = PositionSettings(max_tilt=math.radians(3.0))  # hard CBFs: cbf_slack="none"
    state = np.array([5.0, 0.0, 5.0, 0.0, 0.0, 0.0])
    snap = ObstacleSnapshot(
        np.array([[5.5, 5.0]]), np.array([[-1.0, 0.0]]), np.zeros((1, 2)), np.array([0.5])
    )
    return settings, state, snap


def test_infeasible_position_qp_falls_back_to_relaxed_barriers() -> None:
    """The uniform relaxation (v0.1's, ``relaxation: uniform``) is the oracle's relaxed QP;
    the prioritised default is tested in ``tests/test_safety.py``, and the backup that may
    replace a relaxed answer in ``tests/test_escape.py`` (off here: ``backup: brake``)."""
    settings, state, snap = _cornered()
    settings = settings.model_copy(update={"relaxation": "uniform", "backup": "brake"})
    assert settings.cbf_slack == "none"
    vehicle = VehicleParams()
    goal = np.array([9.0, 5.0])
    layer = PositionQP(settings, vehicle, Arena())
    barriers = layer.barriers(*p_v(state), snap)
    reference = reference_state(goal)
    hard, _ = layer.build_qp(reference, state, barriers, None)
    assert certainly_infeasible(hard)
    relaxed, _ = layer.build_qp(reference, state, barriers, settings.fallback_cbf_weight)
    expected = solve(relaxed, ORACLE)
    assert expected.status == QPStatus.OPTIMAL

    for solver in (COMPILED, "daqp"):
        ctrl = HierarchicalController(
            ControllerSettings(position=settings, solver=solver), vehicle, SetPoint(goal),
            Arena(),
        )
        # the kernel's first QP is the oracle's hard QP
        assert_same_qp(position_qp(ctrl, 0.0, state, snap), hard)
        ctrl.reset()
        # the whole controller in that state: no exception, the fallback is reported
        cmd = ctrl.step(0.0, state, snap)
        diag = cmd.position
        assert diag.status == QPStatus.INFEASIBLE, solver
        assert diag.fallback == Fallback.RELAXED, solver  # the relaxed QP is always feasible
        assert diag.cbf_slack > 1e-3
        a = cmd.a
        # the answer is the oracle's relaxed QP's answer
        np.testing.assert_allclose(a, expected.x[:2], rtol=1e-6, atol=1e-6, err_msg=solver)
        assert diag.cbf_slack == pytest.approx(expected.x[3], rel=1e-6, abs=1e-9)
        # it meets every barrier row up to the reported slack, and the tilt bound
        short = barriers.c - barriers.G @ a
        assert float(short.max()) == pytest.approx(diag.cbf_slack, rel=1e-6, abs=1e-9)
        assert abs(a[0]) <= math.tan(settings.max_tilt) * (a[1] + vehicle.gravity) + 1e-9
        assert -vehicle.gravity - 1e-9 <= a[1] <= layer.az_max + 1e-9
        assert np.all(np.isfinite(cmd.u))


def test_failed_solves_fall_back_to_the_emergency_brake() -> None:
    # quadprog through qpsolvers refuses the semidefinite H of a linear CLF slack, so both the
    # configured QP and the relaxed one fail: with `backup: brake` the layer must brake, and
    # say so (the escape backup's choice is tested in test_escape.py)
    if "qpsolvers:quadprog" not in available_backends():
        pytest.skip("qpsolvers' quadprog interface is not installed")
    settings = PositionSettings(clf_slack="linear", backup="brake")
    vehicle = VehicleParams()
    az_max = PositionQP(settings, vehicle).az_max
    ctrl = HierarchicalController(
        ControllerSettings(position=settings, solver="qpsolvers:quadprog"), vehicle,
        SetPoint(np.array([9.0, 5.0])), Arena(),
    )
    rng = np.random.default_rng(12)
    for _ in range(20):
        state = random_state(rng)
        state[0], state[2] = rng.uniform(3, 7, 2)
        v = np.array([state[1], state[3]])
        ctrl.reset()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cmd = ctrl.step(0.0, state, random_snapshot(rng), part="position")
        diag, a = cmd.position, cmd.a
        assert diag.status == QPStatus.FAILED
        assert diag.fallback == Fallback.EMERGENCY
        assert np.all(np.isfinite(a))
        # a brake: within the tilt and thrust bounds, never speeding up
        assert -vehicle.gravity - 1e-12 <= a[1] <= az_max + 1e-12
        assert abs(a[0]) <= math.tan(settings.max_tilt) * (a[1] + vehicle.gravity) + 1e-12
        assert float(a @ v) <= 1e-12
        if np.all(np.abs(v) < 2.0):  # unclipped: a = -k v with k > 0
            assert a[0] * v[1] - a[1] * v[0] == pytest.approx(0.0, abs=1e-12)
            assert float(a @ v) < 0.0
