"""Issue 8: the controller's input contract. Each bad input gives a clear error naming it,
or a documented, flagged answer; never a silent one. ``step()`` costs the same at any ``t``.

Each case is built independently of the kernels: the expected position period comes from a
counting loop, the expected refusals from the documented messages."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadcbf.controllers import HierarchicalController
from quadcbf.engine import run_flight
from quadcbf.errors import QuadcbfError
from quadcbf.kernels.layout import PERIOD_TOL
from quadcbf.kernels.layout import Fallback
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Outcome
from quadcbf.kernels.layout import Phase
from quadcbf.kernels.layout import QPStatus
from quadcbf.kernels.layout import StepError
from quadcbf.kernels.step import next_period
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios.builder import build
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_reference
from quadcbf.world.obstacles import Column
from quadcbf.world.obstacles import ObstacleSnapshot

SCENARIO = load_scenario("tuned", [])
STATE = np.array([2.0, 0.0, 2.0, 0.0, 0.0, 0.0])


def controller(arena: bool = True, backup: str = "escape") -> HierarchicalController:
    settings = SCENARIO.controller.model_copy(update={
        "position": SCENARIO.controller.position.model_copy(update={"backup": backup})})
    return HierarchicalController(
        settings, SCENARIO.vehicle, make_reference(SCENARIO),
        make_arena(SCENARIO) if arena else None, SCENARIO.rates,
    )


def snapshot(**changes: object) -> ObstacleSnapshot:
    fields: dict[str, object] = {
        "position": [[5.0, 5.0]], "velocity": [[0.0, 0.0]], "acceleration": [[0.0, 0.0]],
        "radius": [0.5],
    }
    fields.update(changes)
    return ObstacleSnapshot(**fields)  # type: ignore[arg-type]


@pytest.mark.parametrize("field", ["position", "velocity", "acceleration"])
def test_non_finite_obstacle_arrays_are_refused_by_name(field: str) -> None:
    with pytest.raises(QuadcbfError, match=f"obstacles.{field}: must be finite"):
        snapshot(**{field: [[5.0, math.nan]]})


@pytest.mark.parametrize("radius", [[math.nan], [math.inf], [-0.5], [0.0]])
def test_non_finite_negative_or_zero_radii_are_refused(radius: list[float]) -> None:
    with pytest.raises(QuadcbfError, match=r"obstacles\.radius: must be finite and positive"):
        snapshot(radius=radius)


def test_mis_shaped_obstacle_arrays_are_refused() -> None:
    two = [[5.0, 5.0], [6.0, 6.0]]
    with pytest.raises(QuadcbfError, match=r"obstacles.radius: expected shape \(2,\)"):
        snapshot(position=two, velocity=[[0, 0]] * 2, acceleration=[[0, 0]] * 2)
    with pytest.raises(QuadcbfError, match=r"obstacles.velocity: expected shape \(N, 2\)"):
        snapshot(velocity=[[0.0]])


@pytest.mark.parametrize("column", range(11))
def test_a_table_made_without_checks_is_refused_by_the_kernel(column: int) -> None:
    table = snapshot().table.copy()
    table[0, column] = math.nan
    with pytest.raises(QuadcbfError, match="obstacles: every position"):
        controller().step(0.0, STATE, ObstacleSnapshot.from_table(table))


@pytest.mark.parametrize(
    "state, message",
    [
        (STATE[:4], r"state: expected shape \(6,\)"),
        (np.concatenate([STATE, [0.0]]), r"state: expected shape \(6,\)"),
        (np.array([math.nan, 0, 2, 0, 0, 0]), "state: must be 6 finite numbers"),
        (np.array([2, 0, 2, 0, math.inf, 0]), "state: must be 6 finite numbers"),
    ],
)
def test_bad_states_are_refused(state: np.ndarray, message: str) -> None:
    with pytest.raises(QuadcbfError, match=message):
        controller().step(0.0, state, snapshot())


@pytest.mark.parametrize("columns", [5, 10, 12])
def test_a_table_with_other_columns_is_refused_by_the_kernel(columns: int) -> None:
    """A table made without checks (``from_table``) whose rows are not the kernels' 11
    columns: refused, not read past its rows."""
    table = np.zeros((2, columns))
    table[:, 0:2] = [[5.0, 5.0], [7.0, 7.0]]
    with pytest.raises(QuadcbfError, match="obstacles: expected 11 columns a row"):
        controller().step(0.0, STATE, ObstacleSnapshot.from_table(table))


def _misfit_input(case: str, ctrl: HierarchicalController) -> tuple[np.ndarray, np.ndarray, int]:
    """A state, a table and the StepError a direct kernel call must answer them with."""
    table = snapshot().table
    if case == "short state":
        return STATE[:4].copy(), table, StepError.STATE_SHAPE
    if case == "long state":
        return np.concatenate([STATE, [0.0]]), table, StepError.STATE_SHAPE
    if case == "columns":
        return STATE.copy(), np.hstack([table, np.zeros((1, 1))]), StepError.OBSTACLES_SHAPE
    # one row more than the buffers hold with the four walls' rows (ctrl.capacity = n + 4)
    many = np.tile(table, (ctrl.capacity - 3, 1))
    many[:, Column.CENTRE_Y] = np.linspace(1.0, 9.0, many.shape[0])
    return STATE.copy(), many, StepError.OVER_CAPACITY


@pytest.mark.parametrize("entry", ["control_step", "control_step_out", "begin"])
@pytest.mark.parametrize("case", ["short state", "long state", "columns", "over capacity"])
def test_the_compiled_entry_points_refuse_what_does_not_fit_their_buffers(
    entry: str, case: str
) -> None:
    """The kernels index without bounds checks: called directly (not through ``step()``,
    which checks the state and grows the buffers), a state, table or obstacle count that
    does not fit is answered with its error code and nothing is written to the buffers."""
    from quadcbf.kernels import step as kernel

    ctrl = controller()
    x, table, expected = _misfit_input(case, ctrl)
    arrays = (ctrl.params, ctrl.flags, ctrl.memory, ctrl.scratch_f, ctrl.scratch_i)
    scratch = ctrl.scratch_f.copy(), ctrl.scratch_i.copy()
    if entry == "control_step_out":
        out = np.full(200, 7.0)
        assert kernel.control_step_out(0.0, x, table, *arrays, out) == expected
        assert np.all(out == 7.0)
    elif entry == "control_step":
        assert kernel.control_step(0.0, x, table, *arrays) == expected
    else:
        assert kernel.begin(0.0, x, table, *arrays) == Phase.DONE
    assert ctrl.memory[Memory.ERROR] == expected
    assert np.array_equal(ctrl.scratch_f, scratch[0]) and np.array_equal(ctrl.scratch_i, scratch[1])


def test_an_output_array_too_short_for_the_answer_is_refused_not_overrun() -> None:
    from quadcbf.kernels import step as kernel
    from quadcbf.kernels.output import output_size

    ctrl = controller()
    table = snapshot().table
    arrays = (ctrl.params, ctrl.flags, ctrl.memory, ctrl.scratch_f, ctrl.scratch_i)
    buffer = np.full(output_size(ctrl.capacity), 7.0)
    short = buffer[:20]  # shorter than the memory alone
    assert kernel.control_step_out(0.0, STATE, table, *arrays, short) == StepError.OVER_CAPACITY
    assert np.all(buffer == 7.0)
    ctrl.reset()
    assert kernel.control_step_out(0.0, STATE, table, *arrays, buffer) == StepError.NONE
    assert np.array_equal(buffer[: ctrl.memory.size], ctrl.memory, equal_nan=True)


@pytest.mark.parametrize("t", [math.inf, -math.inf, math.nan])
def test_non_finite_time_is_refused(t: float) -> None:
    with pytest.raises(QuadcbfError, match="t: must be finite"):
        controller().step(t, STATE, snapshot())


def test_time_going_backwards_is_refused_until_reset() -> None:
    ctrl = controller()
    ctrl.step(1.0, STATE, snapshot())
    with pytest.raises(QuadcbfError, match="t: time went backwards"):
        ctrl.step(0.5, STATE, snapshot())
    ctrl.reset()
    assert ctrl.step(0.5, STATE, snapshot()).position_updated


def counted_period(next_index: float, t: float, period: float) -> float:
    """The position period after ``t`` by counting up, as the kernel did before (O(t))."""
    while next_index * period <= t + PERIOD_TOL:
        next_index += 1.0
    return next_index


def test_next_period_equals_counting_up() -> None:
    rng = np.random.default_rng(8)
    for _ in range(4000):
        period = float(rng.choice([0.01, 0.02, 1 / 30, 0.1, 1 / 7]))
        start = float(rng.integers(0, 200))
        # times near period boundaries, where rounding decides
        t = float(rng.integers(0, 300)) * period + float(rng.choice([0, 1e-13, -1e-13, 1e-9]))
        t = max(t, 0.0)
        assert next_period(start, t, period) == counted_period(start, t, period)


def test_step_at_an_epoch_time_base_answers_as_at_zero() -> None:
    # a set-point reference does not depend on t: the answer at t = 1.7e9 s (a counting
    # loop would take minutes) and at t = 1e300 is the answer at t = 0
    at_zero = controller().step(0.0, STATE, snapshot())
    for t in (1.7e9, 1e300):
        ctrl = controller()
        cmd = ctrl.step(t, STATE, snapshot())
        assert np.array_equal(cmd.u, at_zero.u)
        assert cmd.position_updated
        next_update = ctrl.memory[Memory.NEXT_UPDATE] / SCENARIO.rates.position
        # at 1e300 s, k + 1 == k in floats: the next period can only be t itself
        assert next_update > t if t < 1e15 else next_update >= t


def test_a_vehicle_outside_the_arena_is_answered_and_flagged() -> None:
    cmd = controller().step(0.0, np.array([-0.5, 0.0, 5.0, 0.0, 0.0, 0.0]), snapshot())
    assert cmd.violated == ["left"]
    assert cmd.a[0] > 0.0  # pushed back in
    below = controller().step(0.0, np.array([3.0, 0.0, -0.3, 0.0, 0.0, 0.0]), snapshot())
    assert below.violated == ["ground"]
    assert below.a[1] > 0.0
    assert controller().step(0.0, STATE, snapshot()).violated == []


@pytest.mark.parametrize("backup, fallback", [("brake", Fallback.EMERGENCY),
                                              ("escape", Fallback.BACKUP)])
def test_a_vehicle_inside_an_obstacle_gets_a_flagged_safe_command(
    backup: str, fallback: Fallback
) -> None:
    """Inside an obstacle no QP is feasible: the brake (``backup: brake``) or the backup
    manoeuvre (the default), flagged as such and naming the violated barrier."""
    inside = np.array([5.0, 0.3, 5.0, 0.0, 0.0, 0.0])
    cmd = controller(backup=backup).step(0.0, inside, snapshot())
    assert cmd.violated == ["obstacle 0"]
    assert cmd.position.status != QPStatus.OPTIMAL
    assert cmd.position.fallback == fallback
    assert np.all(np.isfinite(cmd.a))
    if backup == "brake":
        assert cmd.a[0] < 0.0  # the brake opposes the velocity


def test_without_an_arena_no_side_is_flagged() -> None:
    cmd = controller(arena=False).step(0.0, np.array([-0.5, 0.0, 5.0, 0.0, 0.0, 0.0]),
                                       snapshot())
    assert cmd.violated == []


@pytest.mark.parametrize(
    "override, field",
    [
        ("obstacles=[{radius: 0.3, motion: {kind: sinusoid, center: [5, 5], "
         "amplitude: [1, 1], omega: [1.0e+300, 1]}}]", "obstacles.0.motion"),
        ("obstacles=[{radius: 0.3, motion: {kind: sinusoid, center: [5, 5], "
         "amplitude: [1.0e+200, 1], omega: [1.0e+110, 1]}}]", "obstacles.0.motion"),
        ("obstacles=[{radius: 0.3, motion: {kind: constant_velocity, position: [5, 5], "
         "velocity: [1.0e+307, 0]}}]", "obstacles.0.motion"),
    ],
)
def test_motions_that_overflow_within_the_flight_are_refused(override: str, field: str) -> None:
    with pytest.raises(QuadcbfError, match=f"{field}: its position, velocity or acceleration "
                                           "overflows"):
        load_scenario("tuned", [override])


def test_a_sinusoid_that_stays_finite_is_accepted() -> None:
    load_scenario("tuned", ["obstacles=[{radius: 0.3, motion: {kind: sinusoid, "
                            "center: [5, 5], amplitude: [1, 1], omega: [3, 1]}}]"])


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_an_obstacle_that_overflows_mid_flight_stops_the_flight_as_non_finite(
    engine: str,
) -> None:
    scenario = load_scenario("crossing", ["duration=3"])
    setup = build(scenario)
    field = setup.simulator.obstacles
    # past validation: the velocity slot of the constant-velocity law, so large that the
    # position overflows to inf at t = 1.8 s
    field.parameters[0, 2] = 1e308
    field.parameters[0, 4] = 0.0  # t0: the overflow comes at t = 1.8 s, not at once
    result = run_flight(setup.simulator, scenario.start_state(), engine)
    assert result.outcome.name == Outcome.NON_FINITE.name
    assert 1.7 < result.t_end < 1.9


def test_the_flight_clock_stops_at_the_first_non_finite_true_state() -> None:
    from quadcbf.simulator import FlightTicks
    from quadcbf.world import ObstacleField

    x = STATE.copy()
    heard: list[float] = []
    clock = FlightTicks(200, 0.01, ObstacleField([]), x, heard.append)
    for k, t, snap in clock:
        assert t == k * 0.01
        assert snap.table.shape[0] == 0
        if k == 5:
            x[0] = math.inf  # read at the next tick, which is not given
    assert clock.k == 6
    assert heard == pytest.approx([0.0, 0.02, 0.04, 0.06])  # every 200 // 100 ticks


def test_plant_and_motion_inputs_are_refused_by_name() -> None:
    from quadcbf.model.plant import PlanarQuadrotor
    from quadcbf.world.motion import ConstantVelocity

    plant = PlanarQuadrotor(SCENARIO.vehicle)
    with pytest.raises(QuadcbfError, match=r"state: expected shape \(6,\), got \(4,\)"):
        plant.dynamics(STATE[:4], np.zeros(2))
    with pytest.raises(QuadcbfError, match="u: must be finite"):
        plant.dynamics(STATE, np.array([math.nan, 0.0]))
    with pytest.raises(QuadcbfError, match=r"velocity: expected shape \(2,\), got \(3,\)"):
        ConstantVelocity([1.0, 2.0], [0.0, 0.0, 0.0])
    with pytest.raises(QuadcbfError, match="t0: must be finite"):
        ConstantVelocity([1.0, 2.0], [0.0, 0.0], t0=math.inf)
