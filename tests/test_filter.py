"""The safety filter against an independent QP: quadprog's solution of
``min |a - a_nom|²`` under the barrier rows of the NumPy oracle (:mod:`oracle.cbf`), the
tilt cone and the thrust bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
import quadprog

from oracle.cbf import obstacle_barriers
from oracle.cbf import stack_barriers
from oracle.cbf import wall_barriers
from quadcbf.errors import QuadcbfError
from quadcbf.filter import SafetyFilter
from quadcbf.kernels.layout import Fallback
from quadcbf.settings import ControllerSettings
from quadcbf.settings import VehicleParams
from quadcbf.world import Arena
from quadcbf.world import ObstacleSnapshot

ARENA = Arena(0.0, 10.0, 0.0, 10.0)


def snapshot(rng: np.random.Generator, n: int) -> ObstacleSnapshot:
    return ObstacleSnapshot(
        position=rng.uniform(2.0, 8.0, (n, 2)),
        velocity=rng.normal(0.0, 0.5, (n, 2)),
        acceleration=rng.normal(0.0, 0.2, (n, 2)),
        radius=rng.uniform(0.3, 0.8, n),
    )


def oracle_answer(
    state: np.ndarray, obstacles: ObstacleSnapshot, a_nom: np.ndarray, settings: ControllerSettings
) -> np.ndarray:
    """quadprog on ``min |a - a_nom|²`` s.t. the oracle rows (all of them, no selection)."""
    s = settings.position
    vehicle = VehicleParams()
    p = np.array([state[0], state[2]])
    v = np.array([state[1], state[3]])
    inflation = vehicle.collision_radius + s.safety_margin
    rows = stack_barriers(
        obstacle_barriers(p, v, obstacles, inflation, s.cbf.alpha, s.cbf.beta),
        wall_barriers(p, v, ARENA, inflation, s.cbf.alpha, s.cbf.beta),
    )
    g = vehicle.gravity
    tan = math.tan(s.max_tilt)
    az_max = 2.0 * vehicle.max_rotor_force / vehicle.mass * math.cos(s.max_tilt) - g
    # quadprog: min ½xᵀGx - aᵀx  s.t.  Cᵀx >= b
    C = [rows.G, [[-1.0, tan], [1.0, tan]], [[0.0, 1.0], [0.0, -1.0]]]
    b = [rows.c, [-tan * g, -tan * g], [-g, -az_max]]
    answer = quadprog.solve_qp(
        2.0 * np.eye(2), 2.0 * a_nom, np.vstack(C).T, np.concatenate(b), 0
    )[0]
    return np.asarray(answer)


def random_states(seed: int, count: int) -> list[tuple[np.ndarray, ObstacleSnapshot, np.ndarray]]:
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        obstacles = snapshot(rng, int(rng.integers(1, 7)))
        p = rng.uniform(1.0, 9.0, 2)
        gaps = np.linalg.norm(obstacles.position - p, axis=1) - obstacles.radius
        if gaps.min() < 0.3:
            continue
        v = rng.normal(0.0, 1.5, 2)
        state = np.array([p[0], v[0], p[1], v[1], rng.normal(0, 0.1), rng.normal(0, 0.3)])
        cases.append((state, obstacles, rng.normal(0.0, 4.0, 2)))
    return cases


@pytest.mark.parametrize("selection", [True, False])
def test_filter_equals_independent_qp(selection: bool) -> None:
    settings = ControllerSettings.model_validate({"position": {"selection": selection}})
    safety = SafetyFilter(settings=settings, arena=ARENA)
    intervened = infeasible = 0
    for state, obstacles, a_nom in random_states(7, 60):
        safety.reset()
        result = safety.filter(0.0, state, obstacles, a_nom)
        try:
            expected = oracle_answer(state, obstacles, a_nom, settings)
        except ValueError:  # quadprog: the hard rows admit no acceleration
            infeasible += 1
            assert result.fallback != Fallback.NONE
            assert not result.safe
            continue
        assert result.fallback == Fallback.NONE
        np.testing.assert_allclose(result.a, expected, atol=1e-6, rtol=1e-6)
        intervened += result.intervened
    # every kind of case was exercised: passed unchanged, projected, no safe answer
    assert 5 < intervened < 60 - infeasible
    assert infeasible < 10


def test_safe_nominal_passes_unchanged() -> None:
    safety = SafetyFilter(arena=ARENA)
    obstacles = ObstacleSnapshot([[8.0, 8.0]], [[0.0, 0.0]], [[0.0, 0.0]], radius=[0.5])
    state = np.array([3.0, 0.0, 3.0, 0.0, 0.0, 0.0])
    a_nom = np.array([0.3, -0.2])
    result = safety.filter(0.0, state, obstacles, a_nom)
    assert not result.intervened
    np.testing.assert_allclose(result.a, a_nom, atol=1e-9)
    assert result.active == ()


def test_unsafe_nominal_is_projected() -> None:
    safety = SafetyFilter(arena=ARENA)
    # flying at 2 m/s straight at a disc 1 m ahead, asked to speed up
    obstacles = ObstacleSnapshot([[5.0, 5.0]], [[0.0, 0.0]], [[0.0, 0.0]], radius=[0.5])
    state = np.array([3.5, 2.0, 5.0, 0.0, 0.0, 0.0])
    a_nom = np.array([2.0, 0.0])
    result = safety.filter(0.0, state, obstacles, a_nom)
    assert result.intervened
    assert "obstacle[0]" in result.active
    assert result.a[0] < 0.0  # it brakes
    expected = oracle_answer(state, obstacles, a_nom, ControllerSettings())
    np.testing.assert_allclose(result.a, expected, atol=1e-6)
    # the answer lies on the barrier's row: the projection of a_nom onto it
    assert result.correction == pytest.approx(np.linalg.norm(expected - a_nom), abs=1e-6)


def test_physical_inputs() -> None:
    safety = SafetyFilter(arena=ARENA)
    vehicle = VehicleParams()
    state = np.array([3.0, 0.0, 3.0, 0.0, 0.1, 0.0])
    u1 = vehicle.mass * vehicle.gravity * 1.1
    result = safety.filter_inputs(0.0, state, None, [u1, 0.0])
    phi = 0.1
    expected = [-(u1 / vehicle.mass) * math.sin(phi), u1 / vehicle.mass * math.cos(phi) - 9.81]
    np.testing.assert_allclose(result.a_nominal, expected, rtol=1e-12)
    assert not result.intervened
    assert result.u is not None and result.u.shape == (2,)
    assert result.attitude is not None
    safety.reset()
    roll = safety.filter_thrust_roll(0.0, state, None, [u1, -0.2])
    assert roll.a_nominal[0] == pytest.approx((u1 / vehicle.mass) * math.sin(0.2))


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda f: f.filter(0.0, np.zeros(5), None, [0.0, 0.0]), "state"),
        (lambda f: f.filter(0.0, np.full(6, np.nan), None, [0.0, 0.0]), "state"),
        (lambda f: f.filter(0.0, np.zeros(6) + 5, None, [0.0, np.inf]), "a_nominal"),
        (lambda f: f.filter(0.0, np.zeros(6) + 5, None, "up"), "a_nominal"),
        (lambda f: f.filter(math.nan, np.zeros(6) + 5, None, [0.0, 0.0]), "t"),
        (lambda f: f.filter(0.0, np.zeros(6) + 5, [[1, 2]], [0.0, 0.0]), "obstacles"),
        (lambda f: f.filter_inputs(0.0, np.zeros(6) + 5, None, [1.0]), "u_nominal"),
        (lambda f: f.filter_inputs(0.0, np.zeros(6) + 5, None, [-1.0, 0.0]), "u1"),
    ],
)
def test_inputs_are_validated(call, name: str) -> None:  # type: ignore[no-untyped-def]
    safety = SafetyFilter(arena=ARENA)
    with pytest.raises(QuadcbfError, match=f"^{name}:"):
        call(safety)


def test_constructor_is_validated() -> None:
    with pytest.raises(QuadcbfError, match=r"^settings:"):
        SafetyFilter(settings={"position": {}})  # type: ignore[arg-type]
    with pytest.raises(QuadcbfError, match=r"^arena:"):
        SafetyFilter(arena=(0, 10, 0, 10))  # type: ignore[arg-type]
