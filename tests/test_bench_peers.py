"""The peer benchmark's problem is our position layer's, and cbfpy solves it.

The first tests need no cbfpy: the safety-filter QP's rows (built by NumPy) are the
time-varying HOCBF ``ḧ + βḣ + αh >= 0`` (checked by finite differences of ``h`` along the
exact motion of vehicle and obstacles), the exact solver is exact, and the kernel rows
(:func:`quadcbf.kernels.barriers.barrier_rows`) give the same rows and answer. The rest
need cbfpy (``pip install 'quadcbf[peers]'``) and are skipped without it. No timing is
asserted: these machines are shared.
"""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

from quadcbf.bench import peers
from quadcbf.controllers.reference import SetPoint
from quadcbf.settings import HOCBFSettings
from quadcbf.settings import PositionSettings
from quadcbf.settings import VehicleParams
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleSnapshot

SETTINGS = PositionSettings()
VEHICLE = VehicleParams()
ARENA = Arena()
GOAL = np.array([8.0, 8.0])
TAU = 0.05  # finite-difference step in time, s


def accelerating_cases(
    n: int, count: int, seed: int
) -> tuple[list[np.ndarray], list[ObstacleSnapshot]]:
    """Seeded cases whose obstacles also accelerate (``ö != 0``), so the ``ö`` term of the
    rows is exercised."""
    states, snaps = peers.random_cases(n, count, seed, SETTINGS, VEHICLE, ARENA, GOAL)
    rng = np.random.default_rng(seed + 1000)
    out = [
        ObstacleSnapshot(s.position, s.velocity, rng.uniform(-2.0, 2.0, (n, 2)), s.radius)
        for s in snaps
    ]
    return states, out


def barrier_along(
    t: float, x: np.ndarray, a: np.ndarray, snap: ObstacleSnapshot
) -> np.ndarray:
    """Every ``h`` (obstacles, then walls) at time ``t`` along ``p(t) = p + vt + ½at²``,
    ``o(t) = o + ȯt + ½öt²``: the motion that the rows' ``a`` and ``ö`` describe."""
    p = np.array([x[0], x[2]]) + np.array([x[1], x[3]]) * t + 0.5 * a * t * t
    o = snap.position + snap.velocity * t + 0.5 * snap.acceleration * t * t
    r = VEHICLE.collision_radius + SETTINGS.safety_margin
    R = snap.radius + r
    h_obs = np.sum((p - o) ** 2, axis=1) - R * R
    h_wall = np.array(
        [p[0] - ARENA.y_min, ARENA.y_max - p[0], p[1] - ARENA.z_min, ARENA.z_max - p[1]]
    ) - r
    return np.concatenate([h_obs, h_wall])


def hocbf_by_differences(x: np.ndarray, a: np.ndarray, snap: ObstacleSnapshot) -> np.ndarray:
    """``ḧ + βḣ + αh`` at ``t = 0`` from central differences of :func:`barrier_along`,
    Richardson-extrapolated from steps ``τ`` and ``τ/2``: ``h(t)`` is a quartic, so the
    central differences' errors are ``c τ²`` exactly and the extrapolation removes them
    (only round-off is left)."""

    def central(step: float) -> tuple[np.ndarray, np.ndarray]:
        hm, h0, hp = (barrier_along(t, x, a, snap) for t in (-step, 0.0, step))
        return (hp - hm) / (2 * step), (hp - 2 * h0 + hm) / step**2

    d1, dd1 = central(TAU)
    d2, dd2 = central(TAU / 2)
    hdot = (4 * d2 - d1) / 3
    hddot = (4 * dd2 - dd1) / 3
    h0 = barrier_along(0.0, x, a, snap)
    return hddot + SETTINGS.cbf.beta * hdot + SETTINGS.cbf.alpha * h0


def test_exact_rows_are_the_time_varying_hocbf() -> None:
    states, snaps = accelerating_cases(6, 5, seed=3)
    rng = np.random.default_rng(7)
    ref = SetPoint(GOAL)
    for x, snap in zip(states, snaps, strict=True):
        u = peers.nominal_input(x, SETTINGS, ref)
        pr = peers.filter_problem(x, snap, SETTINGS, VEHICLE, ARENA, u)
        assert pr.rows == snap.count + 4
        for _ in range(3):
            a = rng.uniform(-5.0, 5.0, 2)
            fd = hocbf_by_differences(x, a, snap)
            assert pr.G @ a - pr.c == pytest.approx(fd, rel=1e-9, abs=1e-9)


def test_hocbf_gains_factor_the_condition() -> None:
    for alpha, beta in ((3.0, 4.0), (1.0, 2.0), (2.0, 5.0)):
        k1, k2 = peers.hocbf_gains(alpha, beta)
        assert k1 + k2 == pytest.approx(beta)
        assert k1 * k2 == pytest.approx(alpha)
        assert 0 < k1 <= k2
    HOCBFSettings(alpha=4.0, beta=4.0)  # the repeated root is valid, and gives k1 = k2
    assert peers.hocbf_gains(4.0, 4.0) == pytest.approx((2.0, 2.0))


def test_box_and_nominal_input() -> None:
    box = peers.actuator_box(SETTINGS, VEHICLE)
    assert box is not None
    lb, ub = box
    g = VEHICLE.gravity
    assert lb[1] == -g
    top = 2 * VEHICLE.max_rotor_force / VEHICLE.mass * np.cos(SETTINGS.max_tilt)
    assert ub[1] == pytest.approx(top - g)
    assert ub[0] == pytest.approx(np.tan(SETTINGS.max_tilt) * top)
    assert lb[0] == -ub[0]
    assert peers.actuator_box(SETTINGS, VehicleParams(thrust_to_weight=None)) is None
    # the LQR law of the CLF's Riccati problem: k_p = 1, k_d = 2 for the default weights
    x = np.array([1.0, 0.5, 2.0, -0.5, 0.0, 0.0])
    u = peers.nominal_input(x, SETTINGS, SetPoint(np.array([3.0, 3.0])))
    assert u == pytest.approx([2.0 - 2 * 0.5, 1.0 + 2 * 0.5])


def test_exact_solver_agrees_with_quadprog_and_the_layer() -> None:
    quadprog = pytest.importorskip("quadprog")
    states, snaps = accelerating_cases(15, 8, seed=5)
    ref = SetPoint(GOAL)
    box = peers.actuator_box(SETTINGS, VEHICLE)
    assert box is not None
    fast = peers.layer_filter(SETTINGS, VEHICLE, ARENA, box)
    for x, snap in zip(states, snaps, strict=True):
        u = peers.nominal_input(x, SETTINGS, ref)
        pr = peers.filter_problem(x, snap, SETTINGS, VEHICLE, ARENA, u)
        a, _lam = peers.solve_exact(pr)
        assert np.all(pr.G @ a >= pr.c - 1e-9)
        assert np.all(a >= pr.lb - 1e-12)
        assert np.all(a <= pr.ub + 1e-12)
        C = np.vstack([pr.G, np.eye(2), -np.eye(2)]).T
        b = np.concatenate([pr.c, pr.lb, -pr.ub])
        ref_a = quadprog.solve_qp(2.0 * np.eye(2), 2.0 * u, C, b)[0]
        assert a == pytest.approx(ref_a, abs=1e-9)
        assert fast(x, snap, u) == pytest.approx(a, abs=1e-12)


def test_exact_solver_names_an_infeasible_problem() -> None:
    pytest.importorskip("daqp")
    # a_y >= 1 and -a_y >= 1 cannot both hold; no box (unlimited thrust)
    lb, ub = peers._box_bounds(None)
    assert np.all(lb == -np.inf) and np.all(ub == np.inf)
    pr = peers.FilterProblem(
        np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([1.0, 1.0]), lb, ub, np.zeros(2)
    )
    with pytest.raises(ValueError, match=r"the safety-filter QP was not solved \(DAQP exit flag"):
        peers.solve_exact(pr)


def test_kernel_rows_are_the_numpy_rows() -> None:
    from quadcbf.controllers.params import controller_params
    from quadcbf.kernels.barriers import barrier_rows
    from quadcbf.settings import ControllerSettings
    from quadcbf.settings import Rates
    from quadcbf.world.arena import Arena

    states, snaps = accelerating_cases(12, 4, seed=9)
    settings = ControllerSettings(position=SETTINGS.model_copy(update={"selection": False}))
    params, flags = controller_params(settings, VEHICLE, Arena(), Rates(), None, True, False)
    for x, snap in zip(states, snaps, strict=True):
        pr = peers.filter_problem(x, snap, SETTINGS, VEHICLE, ARENA, np.zeros(2))
        G, c, h = np.zeros((16, 2)), np.zeros(16), np.zeros(16)
        keep = np.zeros(16, dtype=np.int64)
        assert barrier_rows(x, snap.table, params, flags, np.inf, G, c, h, keep) == 16
        np.testing.assert_allclose(G, pr.G, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(c, pr.c, rtol=1e-12, atol=1e-10)
        assert np.all(keep == 1)


def test_position_layer_runs_the_position_layer() -> None:
    states, snaps = accelerating_cases(5, 3, seed=4)
    layer = peers.position_layer(SETTINGS, VEHICLE, ARENA, SetPoint(GOAL))
    for x, snap in zip(states, snaps, strict=True):
        a = layer(0.0, x, snap)
        assert a.shape == (2,) and np.all(np.isfinite(a))
    # going back in time is allowed: each call forgets the last time
    assert np.all(np.isfinite(layer(0.0, states[0], snaps[0])))


def test_random_cases_are_feasible_and_clear() -> None:
    states, snaps = peers.random_cases(30, 10, 1, SETTINGS, VEHICLE, ARENA, GOAL)
    assert len(states) == len(snaps) == 10
    r = VEHICLE.collision_radius + SETTINGS.safety_margin
    for x, snap in zip(states, snaps, strict=True):
        p = np.array([x[0], x[2]])
        assert np.all(np.linalg.norm(snap.position - p, axis=1) > snap.radius + r)
        assert ARENA.contains(p, r)
        assert np.all(snap.acceleration == 0.0)
        assert np.array_equal(snap.radius, snaps[0].radius)
    again, _ = peers.random_cases(30, 10, 1, SETTINGS, VEHICLE, ARENA, GOAL)
    assert np.array_equal(np.array(states), np.array(again))


def test_missing_cbfpy_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "cbfpy", None)  # as if it were not installed
    monkeypatch.setattr(os, "environ", os.environ.copy())  # JAX's defaults stay here
    with pytest.raises(ImportError, match=r"pip install 'quadcbf\[peers\]'"):
        peers.run_peer_bench(counts=(1,), samples=1)


# -- with cbfpy -----------------------------------------------------------------------
# DAQP is exact to round-off; cbfpy's solvers stop at their tolerance ``solver_tol``
# (qpax: KKT residual of its interior point; elastiqp: eps_abs of its active set). With
# solver_tol = 1e-6 the answers agree to 1e-5 m/s² (measured: ≤ 1e-7 qpax, ≤ 1e-14
# elastiqp).
ANSWER_TOL = 1e-5


def test_cbfpy_rows_are_ours() -> None:
    pytest.importorskip("cbfpy")
    states, snaps = accelerating_cases(5, 4, seed=11)
    cbf = peers.make_cbfpy_filter(snaps[0].radius, SETTINGS, VEHICLE, ARENA, "qpax")
    rng = np.random.default_rng(2)
    ref = SetPoint(GOAL)
    for x, snap in zip(states, snaps, strict=True):
        z, acc = peers.augmented_state(x, snap)
        G, c = peers.cbfpy_rows(cbf, z, acc)
        u = peers.nominal_input(x, SETTINGS, ref)
        pr = peers.filter_problem(x, snap, SETTINGS, VEHICLE, ARENA, u)
        np.testing.assert_allclose(G, pr.G, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(c, pr.c, rtol=1e-12, atol=1e-10)
        # cbfpy's condition for a given a is ḧ + βḣ + αh along the true motion
        for _ in range(3):
            a = rng.uniform(-5.0, 5.0, 2)
            fd = hocbf_by_differences(x, a, snap)
            assert G @ a - c == pytest.approx(fd, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("backend", peers.available_backends())
def test_cbfpy_answers_are_the_exact_answers(backend: str) -> None:
    pytest.importorskip("cbfpy")
    states, snaps = accelerating_cases(15, 12, seed=13)
    res = peers.cbfpy_position_filter(
        states, snaps, SETTINGS, VEHICLE, ARENA, SetPoint(GOAL), backend=backend, rounds=1
    )
    assert res.answers.shape == res.exact.shape == (12, 2)
    assert res.max_answer_error < ANSWER_TOL
    assert res.layer_error < 1e-12
    # the elastic form is exact only while every multiplier is below its penalty (1e3)
    assert res.max_multiplier < 1e3
    # some rows are active, or the comparison would say little
    nominal = np.array([peers.nominal_input(x, SETTINGS, SetPoint(GOAL)) for x in states])
    assert np.max(np.abs(res.exact - nominal)) > 0.1
    assert res.times_us.shape == res.ours_us.shape == res.ours_numpy_us.shape == (12,)
    assert res.filter_us.shape == (12,)
    assert np.all(res.times_us > 0)


def test_run_peer_bench_rows() -> None:
    pytest.importorskip("cbfpy")
    rows = peers.run_peer_bench(counts=(2,), samples=4, rounds=1, backends=("qpax",))
    assert len(rows) == 1
    row = rows[0]
    assert row["name"] == "cbfpy safety_filter (position rows)"
    assert row["obstacles"] == 2
    for key in ("median_us", "p90_us", "ours_median_us", "ratio", "filter_median_us",
                "ratio_filter", "max_answer_error"):
        assert np.isfinite(row[key])
    assert row["ratio"] == pytest.approx(row["median_us"] / row["ours_median_us"])
    assert row["ratio_filter"] == pytest.approx(row["median_us"] / row["filter_median_us"])
    assert row["max_answer_error"] < ANSWER_TOL
    assert "backend" in peers.format_rows(rows)


def test_bench_rows_on_the_recorded_states() -> None:
    pytest.importorskip("cbfpy")
    from quadcbf.bench import suite

    rec = suite.record(suite.bench_scenario(3), 4)
    row = peers.bench_rows(rec, backend="qpax", rounds=1)
    assert row["obstacles"] == 3 and row["calls"] == 4
    assert row["max_answer_error"] < ANSWER_TOL
    assert row["layer_error"] < 1e-12
