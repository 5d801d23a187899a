"""The per-tick kernels' shortcuts give exactly what the plain computation gives:

- the collision pass skips the square root of discs that cannot be the nearest
  (``barriers.collision_clearance``): checked against a brute-force minimum of
  ``barriers.shape_gap`` over every obstacle, on random fields and on built near-ties;
- the finiteness check reads C-contiguous arrays as one flat run (``kernels.finite``):
  checked against ``numpy.isfinite`` on every layout the kernels can be handed;
- a sinusoid whose axes share frequency and phase takes one sine and cosine for both
  (``motion.obstacle_states``): checked against the closed form in NumPy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadcbf.kernels import barriers
from quadcbf.kernels.finite import all_finite
from quadcbf.kernels.layout import OBSTACLE_COLUMNS
from quadcbf.kernels.layout import Hit
from quadcbf.kernels.layout import MotionKind
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Shape
from quadcbf.kernels.motion import MPAR_WIDTH
from quadcbf.kernels.motion import finite_table
from quadcbf.kernels.motion import obstacle_states
from quadcbf.kernels.plant import finite_state

ARENA = np.array([-50.0, 50.0, -50.0, 50.0])


def _table(centres: np.ndarray, sizes: np.ndarray, ellipses: np.ndarray) -> np.ndarray:
    table = np.zeros((len(centres), OBSTACLE_COLUMNS))
    table[:, Obstacle.CENTRE_Y] = centres[:, 0]
    table[:, Obstacle.CENTRE_Z] = centres[:, 1]
    table[:, Obstacle.SHAPE] = np.where(ellipses, float(Shape.ELLIPSE), float(Shape.DISC))
    table[:, Obstacle.SIZE_A] = sizes
    table[:, Obstacle.SIZE_B] = np.where(ellipses, 0.5 * sizes, sizes)
    table[:, Obstacle.ANGLE] = np.where(ellipses, 0.7, 0.0)
    table[:, Obstacle.BOUND] = sizes
    return table


def _brute_force(x: np.ndarray, table: np.ndarray, radius: float) -> tuple[int, int, float, int]:
    """``collision_clearance`` computed plainly: every gap, the first smallest."""
    gaps = [barriers.shape_gap(x[0], x[2], table, j, radius) for j in range(len(table))]
    nearest = int(np.argmin(gaps)) if gaps else -1  # argmin: the first of equal minima
    gap_min = gaps[nearest] if gaps else math.inf
    if gaps and gap_min < 0.0:
        return int(Hit.OBSTACLE), nearest, gap_min, nearest
    sides = [x[0] - ARENA[0] - radius, ARENA[1] - x[0] - radius, x[2] - ARENA[2] - radius,
             ARENA[3] - x[2] - radius]
    worst = int(np.argmin(sides))
    if sides[worst] < 0.0:
        return int(Hit.WALL), worst, gap_min, nearest
    return int(Hit.NONE), -1, gap_min, nearest


@pytest.mark.parametrize("seed", range(6))
def test_collision_pass_equals_brute_force_on_random_fields(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 400))
    table = _table(rng.uniform(-5, 5, (n, 2)), rng.uniform(0.01, 0.6, n), rng.random(n) < 0.2)
    for _ in range(40):
        x = np.array([rng.uniform(-5, 5), 0.0, rng.uniform(-5, 5), 0.0, 0.0, 0.0])
        got = barriers.collision_clearance(x, table, 0.15, ARENA)
        assert tuple(got) == _brute_force(x, table, 0.15)


def test_collision_pass_keeps_the_first_of_exact_and_near_ties() -> None:
    # discs on a circle around the vehicle at gaps equal or one rounding apart, in an
    # order that puts the smallest late; then overlapping discs (negative gaps)
    x = np.array([0.3, 0.0, -0.2, 0.0, 0.0, 0.0])
    angles = np.linspace(0.0, 2 * math.pi, 64, endpoint=False)
    distance = np.full(64, 1.7)
    distance[40] = np.nextafter(1.7, 0.0)  # one ulp nearer: the unique nearest
    distance[50] = np.nextafter(1.7, 0.0)  # its tie: the first of the two is reported
    centres = np.column_stack([x[0] + distance * np.cos(angles), x[2] + distance * np.sin(angles)])
    table = _table(centres, np.full(64, 0.4), np.zeros(64, bool))
    assert tuple(barriers.collision_clearance(x, table, 0.2, ARENA)) == _brute_force(x, table, 0.2)
    table[:, Obstacle.SIZE_A] = 2.0  # every disc overlaps the vehicle by ~0.5 m
    table[7, Obstacle.SIZE_A] = 2.5
    assert tuple(barriers.collision_clearance(x, table, 0.2, ARENA)) == _brute_force(x, table, 0.2)
    # the vehicle at a disc's centre: |d| = 0 against discs far away
    table = _table(np.array([[5.0, 5.0], [0.3, -0.2], [-4.0, 1.0]]), np.array([0.2, 0.1, 0.3]),
                   np.zeros(3, bool))
    assert tuple(barriers.collision_clearance(x, table, 0.2, ARENA)) == _brute_force(x, table, 0.2)


def test_finiteness_check_agrees_with_numpy_on_every_layout() -> None:
    rng = np.random.default_rng(3)
    base = rng.normal(size=(37, OBSTACLE_COLUMNS))
    layouts = {
        "C": lambda a: np.ascontiguousarray(a),
        "F": lambda a: np.asfortranarray(a),
        "rows strided": lambda a: np.ascontiguousarray(np.repeat(a, 2, axis=0))[::2],
        "columns strided": lambda a: np.ascontiguousarray(np.repeat(a, 2, axis=1))[:, ::2],
    }
    for name, make in layouts.items():
        assert finite_table(make(base)), name
        for value in (math.nan, math.inf, -math.inf):
            for where in ((0, 0), (36, OBSTACLE_COLUMNS - 1), (18, 4)):
                bad = base.copy()
                bad[where] = value
                table = make(bad)
                assert finite_table(table) == bool(np.all(np.isfinite(table))) is False, name
                assert all_finite(table) is False
    state = rng.normal(size=6)
    assert finite_state(state) and finite_state(np.repeat(state, 2)[::2])
    for i in range(6):
        bad_state = state.copy()
        bad_state[i] = math.nan
        assert not finite_state(bad_state)
        assert not finite_state(np.repeat(bad_state, 2)[::2])
    assert finite_state(np.array([*state, math.nan]))  # only the state's entries count


def test_sinusoid_with_shared_and_separate_axes_matches_the_closed_form() -> None:
    rng = np.random.default_rng(11)
    n = 8
    params = np.zeros((n, MPAR_WIDTH))
    params[:, 0:2] = rng.normal(size=(n, 2))
    params[:, 2:4] = rng.uniform(0.5, 3.0, (n, 2))
    params[:, 4] = rng.uniform(0.1, 2.0, n)
    params[:, 6] = rng.uniform(0, 2 * math.pi, n)
    params[:, 5] = params[:, 4]
    params[:, 7] = params[:, 6]
    params[1, 5] = 0.3  # own frequency on z
    params[2, 7] = 1.0  # own phase on z
    params[3, 5], params[3, 7] = 1.9, 4.0  # both
    kind = np.full(n, int(MotionKind.SINUSOID), dtype=np.int64)
    out = np.zeros((n, OBSTACLE_COLUMNS))
    empty = np.zeros((0, 2))
    for t in (0.0, 0.37, 12.5):
        obstacle_states(t, kind, params, empty, np.zeros(0), np.zeros(0), out)
        omega, phase = params[:, 4:6], params[:, 6:8]
        arg = omega * t + phase
        sin = np.vectorize(math.sin)(arg)  # libm's, as the kernel's (NumPy's may differ)
        cos = np.vectorize(math.cos)(arg)
        amp = params[:, 2:4]
        np.testing.assert_array_equal(out[:, 0:2], params[:, 0:2] + amp * sin)
        np.testing.assert_array_equal(out[:, 2:4], amp * omega * cos)
        np.testing.assert_array_equal(out[:, 4:6], -amp * (omega * omega) * sin)


#: what an unwritten log entry would hold in the test below
SENTINEL = 1.2345e300
NO_BARRIER = "controller.position.obstacle_barrier=none"


@pytest.mark.parametrize(
    "engine, name, overrides",
    [
        # a time limit among moving obstacles, reactive in both engines, planned in python's
        ("compiled", "dynamic15", ["duration=1.5", "planner.kind=none"]),
        ("python", "dynamic15", ["duration=1.5", "planner.kind=none"]),
        ("python", "dynamic15", ["duration=1.5"]),
        ("compiled", "tuned", ["duration=0.6", "planner.kind=none"]),
        # a collision ends the flight (no obstacle barrier: it hits obstacle 0 at 5.9 s)
        ("compiled", "crossing", ["planner.kind=none", NO_BARRIER]),
        ("python", "crossing", ["planner.kind=none", NO_BARRIER]),
    ],
)
def test_a_flight_writes_every_entry_of_every_row_it_records(
    monkeypatch: pytest.MonkeyPatch, engine: str, name: str, overrides: list[str]
) -> None:
    """The recorder's arrays are not pre-filled (results/log.py): a flight must write every
    column of each row it hands over, in both engines."""
    from quadcbf.results.log import Recorder
    from quadcbf.results.log import RunLog
    from quadcbf.runner import run
    from quadcbf.scenarios import load_scenario

    made: list[Recorder] = []

    def filled(capacity: int, n_obstacles: int, obstacle_columns: bool = True) -> Recorder:
        recorder = Recorder(capacity, n_obstacles, obstacle_columns)
        for array in recorder.arrays:
            array.fill(SENTINEL)
        made.append(recorder)
        return recorder

    monkeypatch.setattr(RunLog, "recorder", staticmethod(filled))
    result = run(load_scenario(name, overrides), engine=engine)
    assert len(made) == 1 and result.log.length == made[0].length > 0
    assert result.metrics["outcome"] == ("collision" if name == "crossing" else "time_limit")
    for column, values in result.log.trimmed().items():
        assert not np.any(values == SENTINEL), column
