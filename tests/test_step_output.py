"""The Python-facing step's fast path: the compiled step copies its answer into one array
the :class:`Command` owns (``kernels/output.py``), and the step's kernels run without
numba's reference counting (``_nrt=False``).

Checked against the answer read the way the controller read it before, independently of
``kernels/output.py``: ``kernels.step.control_step`` through numba's dispatcher, then the
controller's memory, barrier values and active-set buffers copied out in Python (the
active set kept from the last step that ran the position layer). Seeded states, three
controllers (default, the lag compensation's predicted rows, the backup search) and a
Python QP backend."""

from __future__ import annotations

import sys
from collections.abc import Callable
from collections.abc import Iterator

import numpy as np
import pytest

from quadcbf.controllers import HierarchicalController
from quadcbf.engine import run_flight
from quadcbf.errors import QuadcbfError
from quadcbf.kernels import step as kernel
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import StepPart
from quadcbf.qp import available_backends
from quadcbf.scenarios import build
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_reference
from quadcbf.world.obstacles import ObstacleSnapshot

REACTIVE = "planner.kind=none"  # the paper's reactive controller (the default plans)

PARTS = ("natural", "full", "position", "attitude")
VARIANTS = (
    [],
    ["controller.position.lag_compensation=predictive"],
    ["controller.position.backup=escape", "controller.position.backup_gap=0.3"],
)


def make(overrides: list[str], solver: str | None = None) -> tuple[HierarchicalController, object]:
    """A controller of the 15-mover scenario without timings (solve times would differ
    between two controllers) and the scenario's obstacle field."""
    sc = resolve(load_scenario("dynamic15", [REACTIVE, *overrides]))
    if solver is not None:
        sc = sc.model_copy(
            update={"controller": sc.controller.model_copy(update={"solver": solver})}
        )
    ctrl = HierarchicalController(
        sc.controller, sc.vehicle, make_reference(sc), make_arena(sc), sc.rates, timing=False
    )
    return ctrl, build(sc).obstacles


def states(seed: int, count: int) -> np.ndarray:
    """Seeded states over the arena, moving and tilted."""
    rng = np.random.default_rng(seed)
    x = np.empty((count, 6))
    x[:, 0] = rng.uniform(1.0, 9.0, count)
    x[:, 2] = rng.uniform(1.0, 9.0, count)
    x[:, [1, 3]] = rng.normal(0.0, 1.5, (count, 2))
    x[:, 4] = rng.normal(0.0, 0.3, count)
    x[:, 5] = rng.normal(0.0, 1.0, count)
    return x


def reference_answer(
    ctrl: HierarchicalController, t: float, x: np.ndarray, table: np.ndarray, part: str,
    active: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """One step through the dispatcher, read out of the buffers in Python."""
    ctrl.ensure_capacity(table.shape[0])
    ctrl.memory[Memory.STEP_PART] = float(StepPart[part.upper()].value)
    error = kernel.control_step(
        t, x, table, ctrl.params, ctrl.flags, ctrl.memory, ctrl.scratch_f, ctrl.scratch_i
    )
    assert error == 0
    if ctrl.memory[Memory.POSITION_UPDATED]:
        count = int(ctrl.memory[Memory.POS_N_ACTIVE])
        active = (
            ctrl.regions.active_kind[:count].copy(), ctrl.regions.active_index[:count].copy()
        )
    values = ctrl.regions.values[: table.shape[0] + 4].copy()
    return ctrl.memory.copy(), values, active


@pytest.mark.parametrize("overrides", VARIANTS)
def test_the_command_equals_the_buffers_read_after_a_dispatched_step(overrides: list[str]) -> None:
    ours, field = make(overrides)
    theirs, _ = make(overrides)
    rng = np.random.default_rng(3)
    empty = np.zeros(0, dtype=np.int64)
    active = (empty, empty)
    dt = 1.0 / ours.rates.attitude
    updates = 0
    for k, x in enumerate(states(11, 120)):
        t = k * dt
        part = PARTS[0] if k % 3 else str(rng.choice(PARTS))
        table = field.at(t).table  # type: ignore[attr-defined]
        cmd = ours.step(t, x, ObstacleSnapshot.from_table(table), part)
        assert table.shape[0] == 15
        memory, values, active = reference_answer(theirs, t, x, table, part, active)
        assert np.array_equal(cmd.memory, memory, equal_nan=True)
        assert np.array_equal(cmd.values, values, equal_nan=True)
        assert np.array_equal(cmd.active[0], active[0])
        assert np.array_equal(cmd.active[1], active[1])
        assert cmd.active[0].dtype == np.int64
        updates += int(memory[Memory.POSITION_UPDATED])
    assert 0 < updates < 120  # both kinds of step were compared


@pytest.mark.skipif("daqp" not in available_backends(), reason="needs daqp")
def test_a_python_backend_fills_the_same_output() -> None:
    ctrl, field = make([], solver="daqp")
    for k, x in enumerate(states(5, 20)):
        t = 0.01 * k
        snap = field.at(t)  # type: ignore[attr-defined]
        cmd = ctrl.step(t, x, snap, "full")
        n = snap.table.shape[0]
        assert np.array_equal(cmd.memory, ctrl.memory, equal_nan=True)
        assert np.array_equal(cmd.values, ctrl.regions.values[: n + 4])
        count = int(ctrl.memory[Memory.POS_N_ACTIVE])
        assert np.array_equal(cmd.active[0], ctrl.regions.active_kind[:count])
        assert np.array_equal(cmd.active[1], ctrl.regions.active_index[:count])


def test_a_kept_command_shares_nothing_with_the_controller() -> None:
    ctrl, field = make([])
    xs = states(2, 8)
    first = ctrl.step(0.0, xs[0], field.at(0.0), "full")  # type: ignore[attr-defined]
    kept = (first.memory.copy(), first.values.copy(), first.active, first.position.active)
    assert not np.shares_memory(first.memory, ctrl.memory)
    assert not np.shares_memory(first.values, ctrl.scratch_f)
    for k in range(1, 8):
        ctrl.step(0.01 * k, xs[k], field.at(0.01 * k), "full")  # type: ignore[attr-defined]
    assert np.array_equal(first.memory, kept[0], equal_nan=True)
    assert np.array_equal(first.values, kept[1])
    assert all(np.array_equal(a, b) for a, b in zip(first.active, kept[2], strict=True))
    assert first.position.active == kept[3]


def test_growing_the_buffers_keeps_the_active_set_of_the_last_position_update() -> None:
    ctrl, field = make([])
    snap = field.at(0.0)  # type: ignore[attr-defined]
    x = np.array([5.0, 1.0, 5.0, 0.0, 0.1, 0.0])
    before = ctrl.step(0.0, x, snap, "full").active
    assert before[0].size > 0  # a constraint is active there: the case means something
    many = np.repeat(snap.table, 3, axis=0)  # more rows than the buffers hold
    assert many.shape[0] + 4 > ctrl.capacity
    after = ctrl.step(0.001, x, ObstacleSnapshot.from_table(many), "attitude")
    assert not after.position_updated
    assert all(np.array_equal(a, b) for a, b in zip(before, after.active, strict=True))


@pytest.mark.parametrize("overrides", VARIANTS)
def test_the_kernels_neither_leak_nor_drop_references(overrides: list[str]) -> None:
    """Without reference counting a kernel must not hand an array to a caller that counts
    (it would be freed early) nor take a new one from a kernel that allocates (it would
    never be freed): the reference counts of every array a step touches stay as they were."""
    ctrl, field = make(overrides)
    xs = states(7, 60)
    snap = field.at(0.0)  # type: ignore[attr-defined]
    arrays = (ctrl.params, ctrl.flags, ctrl.memory, ctrl.scratch_f, ctrl.scratch_i, snap.table)
    ctrl.step(0.0, xs[0], snap, "full")  # compiled, buffers sized
    counts = [sys.getrefcount(a) for a in arrays]
    state_count = sys.getrefcount(xs)
    for k in range(1, len(xs)):
        ctrl.step(0.002 * k, xs[k], snap, PARTS[k % 4])
    assert [sys.getrefcount(a) for a in arrays] == counts
    assert sys.getrefcount(xs) == state_count


@pytest.fixture
def nrt_stats() -> Iterator[Callable[[], tuple[int, int]]]:
    """numba's own count of its allocations: ``(allocated - freed, meminfos made -
    meminfos freed)`` while the test runs."""
    from numba.core.runtime import _nrt_python
    from numba.core.runtime import rtsys

    was_on = _nrt_python.memsys_stats_enabled()
    _nrt_python.memsys_enable_stats()

    def live() -> tuple[int, int]:
        s = rtsys.get_allocation_stats()
        return s.alloc - s.free, s.mi_alloc - s.mi_free

    yield live
    if not was_on:
        _nrt_python.memsys_disable_stats()


@pytest.mark.parametrize("overrides", VARIANTS)
def test_a_compiled_flight_neither_leaks_nor_drops_references(
    overrides: list[str], nrt_stats: Callable[[], tuple[int, int]]
) -> None:
    """The same inside the compiled flight loop, which counts references (arrays handed to
    the step there carry numba's reference count, unlike a step's own call from Python);
    and every array numba allocates during the flight (the lag's predicted state and
    table, the escape search's buffers) is freed by the end of it."""
    sc = resolve(load_scenario("dynamic15", [REACTIVE, *overrides, "duration=1.0"]))
    setup = build(sc)
    ctrl = setup.controller
    run_flight(setup.simulator, sc.start_state(), "compiled")  # compiled, buffers sized
    arrays = (ctrl.params, ctrl.flags, ctrl.memory, ctrl.scratch_f, ctrl.scratch_i)
    counts = [sys.getrefcount(a) for a in arrays]
    live = nrt_stats()
    run_flight(setup.simulator, sc.start_state(), "compiled")
    assert [sys.getrefcount(a) for a in arrays] == counts
    assert nrt_stats() == live


def test_the_steps_kernels_are_compiled_without_reference_counting() -> None:
    from quadcbf.kernels.barriers import barrier_rows
    from quadcbf.kernels.barriers import barrier_values
    from quadcbf.qp.compiled import solve_qp

    for dispatcher in (
        kernel.control_step, kernel.control_step_out, kernel.step_output, kernel.begin,
        kernel.advance, barrier_rows, barrier_values, solve_qp,
    ):
        assert dispatcher.targetoptions.get("_nrt") is False, dispatcher


class _Marked(np.ndarray):
    """An ndarray subclass: numba types it as a plain array, the fast path does not take it."""


def _odd_arrays(x: np.ndarray, table: np.ndarray) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The same state and table as types the compiled step was not compiled for."""
    strided = np.zeros((6, 3))
    strided[:, 1] = x
    fortran = np.asfortranarray(np.vstack([table, table]))[: table.shape[0]]
    frozen = table.copy()
    frozen.flags.writeable = False
    return [
        ("subclassed state", x.view(_Marked), table),
        ("strided state", strided[:, 1], table),
        ("Fortran-ordered table", x, fortran),
        ("read-only table", x, frozen),
    ]


def test_every_step_takes_the_compiled_entry_point_and_no_new_specialisation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The step of a float64 C-ordered state and table calls the entry point, once a step.
    A strided, subclassed, read-only or Fortran-ordered input is copied into such arrays and
    takes the entry point too, with the same answer, and numba compiles nothing new for it
    (handed to the dispatcher, each such type would compile the whole step again)."""
    import numba

    from quadcbf.controllers import hierarchical

    ctrl, field = make([])
    other, _ = make([])
    snap = field.at(0.0)  # type: ignore[attr-defined]
    x = states(4, 1)[0]
    ctrl.step(0.0, x, snap, "full")
    other.step(0.0, x, snap, "full")
    out = np.empty(ctrl._out_size)
    args = (0.0, x, snap.table, *ctrl._arrays, out)
    # the entry point is the dispatcher's own pick for these argument types
    chosen = kernel.control_step_out.overloads[tuple(numba.typeof(a) for a in args)]
    assert hierarchical.compiled_step() is chosen.entry_point
    assert ctrl._entry is chosen.entry_point
    compiled_before = list(kernel.control_step_out.signatures)
    calls = []
    entry = ctrl._entry

    def counted(*a: object) -> int:
        calls.append(1)
        return int(entry(*a))

    monkeypatch.setattr(ctrl, "_entry", counted)
    steps = 0
    for k, x in enumerate(states(6, 5)):
        for j, (what, odd_x, odd_table) in enumerate(_odd_arrays(x, snap.table)):
            t = 0.01 * (1 + k * 10 + j)
            fast = other.step(t, x, snap, "full")
            odd = ctrl.step(t, odd_x, ObstacleSnapshot.from_table(odd_table), "full")
            steps += 1
            assert np.array_equal(fast.memory, odd.memory, equal_nan=True), what
            assert np.array_equal(fast.values, odd.values), what
            assert all(np.array_equal(a, b) for a, b in zip(fast.active, odd.active, strict=True))
    assert len(calls) == steps
    assert list(kernel.control_step_out.signatures) == compiled_before


def test_a_table_that_is_not_two_dimensional_is_refused() -> None:
    ctrl, _ = make([])
    with pytest.raises(QuadcbfError, match=r"obstacles: expected a 2-D table"):
        ctrl.step(0.0, states(4, 1)[0], ObstacleSnapshot.from_table(np.zeros(11)), "full")


def test_refusals_are_unchanged_on_the_fast_path() -> None:
    sc = load_scenario("tuned", [REACTIVE])
    ctrl = HierarchicalController(
        sc.controller, sc.vehicle, make_reference(sc), make_arena(sc), sc.rates
    )
    snap = ObstacleSnapshot([[5.0, 5.0]], [[0.0, 0.0]], [[0.0, 0.0]], [0.5])
    x = np.array([2.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    ctrl.step(1.0, x, snap)
    with pytest.raises(QuadcbfError, match="t: time went backwards"):
        ctrl.step(0.5, x, snap)
    with pytest.raises(QuadcbfError, match="state: must be 6 finite numbers"):
        ctrl.step(2.0, np.array([np.nan, 0, 2, 0, 0, 0]), snap)
    with pytest.raises(QuadcbfError, match=r"state: expected shape \(6,\)"):
        ctrl.step(2.0, x[:5], snap)
    with pytest.raises(QuadcbfError, match="part: unknown step part"):
        ctrl.step(2.0, x, snap, "both")
    with pytest.raises(QuadcbfError, match="t: must be finite"):
        ctrl.step(np.inf, x, snap)
    assert ctrl.step(2.0, x, snap).position_updated  # refusals leave it usable
