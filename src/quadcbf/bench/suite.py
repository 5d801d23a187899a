"""The benchmark suite of ``quadcbf bench``.

**Recorded states.** The bench scenario with ``N`` moving obstacles (:func:`bench_scenario`)
is flown once on the default controller and, at evenly spaced position ticks of the first
3 s, one position period of it is kept (:class:`Recording`): the times, states and true
obstacle tables of its ``rates.attitude / rates.position`` attitude ticks, and the virtual
acceleration the position layer chose at its first tick.

**Four kinds of timed call** (:data:`KINDS`), each doing on *every* call what its name says:

- ``position layer``: ``step(t, x, snap, part="position")`` — barrier rows, position QP,
  mapping;
- ``attitude layer``: ``part="attitude"`` — barrier rows, mapping, attitude QP, on the
  recorded acceleration;
- ``full step``: ``part="full"`` — both layers, the position layer forced to run;
- ``10 ms period``: one full step, then the natural steps at the period's next attitude
  ticks (attitude only: the real-time budget of one position period).

Before each timed unit, outside the timed span, the controller's memory is prepared
(:func:`prepare_memory`): time may start again (the recorded periods are replayed several
times), the held acceleration is the recorded one, and both layers' status slots hold a
sentinel, so that afterwards it can be *counted* whether each QP was solved.

Paths: **python-facing** (``HierarchicalController.step`` from Python, ``perf_counter`` per
unit), **compiled** (the same calls of the same kernel function inside compiled code, timed
with the cycle counter: :mod:`quadcbf.bench.compiled_timing`), the **cvxpy baseline**
(:mod:`quadcbf.bench.cvxpy_baseline`, the same four kinds of call), other QP backends
(python-facing full step) and, where cbfpy is installed, its ``safety_filter`` on the same
states (:mod:`quadcbf.bench.peers`).

**Throughput**: whole 10 s trials of the 15-obstacle scenario on all cores; and the
compiled flight loop's cost per control tick.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import platform
import sys
import time
from collections.abc import Callable
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from dataclasses import field
from importlib import metadata
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.bench.compiled_timing import SENTINEL
from quadcbf.bench.compiled_timing import time_compiled
from quadcbf.bench.harness import Timing
from quadcbf.bench.harness import silenced
from quadcbf.bench.harness import summarize
from quadcbf.bench.harness import time_calls
from quadcbf.controllers.hierarchical import Command
from quadcbf.controllers.hierarchical import HierarchicalController
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import StepPart
from quadcbf.qp import COMPILED
from quadcbf.qp import available_backends
from quadcbf.scenarios import Scenario
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios.builder import build
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]

DEFAULT_COUNTS = (1, 5, 10, 15, 30, 100, 300)
# solvers that qpsolvers reaches only through sparse conversions: milliseconds a solve
SLOW_BACKENDS = ("qpsolvers:osqp", "qpsolvers:scs", "qpsolvers:highs", "qpsolvers:clarabel")
# left out unless asked for: qpax through qpsolvers traces a JAX function on every call
# (seconds a solve); it is installed only with the peers extra
UNTIMED_BACKENDS = ("qpsolvers:qpax",)
PYTHON = "python-facing"
COMPILED_PATH = "compiled"
CVXPY = "cvxpy baseline (Clarabel)"


@dataclass(frozen=True)
class CallKind:
    """One kind of timed call: what it does, the step part of its first step and how many
    steps make one timed unit."""

    name: str
    part: str
    ticks: int
    does: str


def call_kinds(ticks_per_period: int) -> tuple[CallKind, ...]:
    """The four kinds of timed call (module docstring) for a period of
    ``ticks_per_period`` attitude ticks."""
    return (
        CallKind("position layer", "position", 1, "rows + position QP + mapping"),
        CallKind("attitude layer", "attitude", 1, "rows + mapping + attitude QP"),
        CallKind("full step", "full", 1, "rows + position QP + mapping + attitude QP"),
        CallKind(
            "10 ms period", "full", ticks_per_period,
            f"1 full step + {ticks_per_period - 1} attitude-only natural steps",
        ),
    )


KIND_NAMES = ("position layer", "attitude layer", "full step", "10 ms period")
_PART_CODES = {p.name.lower(): int(p.value) for p in StepPart}


def bench_scenario(n: int, duration: float = 10.0, seed: int = 0) -> Scenario:
    """``n`` moving obstacles (sinusoidal sweeps and patrols) on the 10 m arena, smaller the
    more there are so that they fit; the reactive controller (``planner.kind: none``: the
    bench times the safety filter, and the planner has its own bench)."""
    r_hi = 0.5 if n <= 15 else (0.3 if n <= 30 else 0.12)
    return load_scenario(
        "dynamic15",
        [
            f"random_obstacles.count={n}",
            f"random_obstacles.radius=[{r_hi / 2}, {r_hi}]",
            "random_obstacles.clearance=0.3",
            f"duration={duration}",
            f"seed={seed}",
            f"name=bench{n}",
            "planner.kind=none",
        ],
    )


@dataclass
class Period:
    """One recorded position period: its ticks' times, states and obstacle snapshots, and
    the virtual acceleration the position layer chose at its first tick."""

    times: Array
    states: Array
    snapshots: list[ObstacleSnapshot]
    accel: Array


@dataclass
class Recording:
    """Recorded periods of one flight, as arrays for the compiled driver and as
    :class:`Period` objects for the Python-facing calls."""

    scenario: Scenario
    times: Array  # (P, K)
    states: Array  # (P, K, 6)
    tables: Array  # (P, K, N, columns)
    accel: Array  # (P, 2)
    periods: list[Period]

    @property
    def ticks(self) -> int:
        """Attitude ticks per position period."""
        return int(self.times.shape[1])

    @property
    def obstacles(self) -> int:
        """Obstacle count."""
        return int(self.tables.shape[2])

    def head(self, count: int) -> Recording:
        """The first ``count`` periods."""
        return Recording(
            self.scenario, self.times[:count], self.states[:count], self.tables[:count],
            self.accel[:count], self.periods[:count],
        )


def reactive(scenario: Scenario) -> Scenario:
    """``scenario`` with ``planner.kind: none``: the paper's reactive controller, the one the
    bench times (the planner has its own bench, ``docs/experiments/planner_replan_bench.py``)."""
    planner = scenario.planner.model_copy(update={"kind": "none"})
    return scenario.model_copy(update={"planner": planner})


def record(scenario: Scenario, samples: int, seconds: float = 3.0) -> Recording:
    """Fly ``scenario`` (resolved, default controller, the reactive reference: the bench
    times the safety filter) for ``seconds`` and keep ``samples`` evenly spaced position
    periods (fewer if the flight has fewer)."""
    sc = resolve(reactive(scenario).model_copy(update={"duration": seconds}))
    setup = build(sc)
    from quadcbf.engine import run_flight

    log = run_flight(setup.simulator, sc.start_state(), "auto").log
    ticks = round(sc.rates.attitude / sc.rates.position)
    updated = np.flatnonzero(np.asarray(log["position_updated"]) != 0)
    starts = updated[updated + ticks <= len(log)]
    if starts.size == 0:
        raise ValueError("the recording flight has no whole position period")
    pick = np.unique(np.linspace(0, starts.size - 1, min(samples, starts.size)).round()).astype(int)
    columns = [np.asarray(log[c], dtype=float) for c in ("y", "vy", "z", "vz", "phi", "omega")]
    all_t = np.asarray(log["t"], dtype=float)
    a_y = np.asarray(log["a_y"], dtype=float)
    a_z = np.asarray(log["a_z"], dtype=float)
    n = len(sc.obstacles)
    p_count = pick.size
    times = np.empty((p_count, ticks))
    states = np.empty((p_count, ticks, 6))
    tables: Array | None = None
    accel = np.empty((p_count, 2))
    periods: list[Period] = []
    for i, s in enumerate(starts[pick]):
        snaps = []
        for j in range(ticks):
            k = int(s) + j
            times[i, j] = all_t[k]
            states[i, j] = [col[k] for col in columns]
            snap = setup.obstacles.at(all_t[k])
            if tables is None:
                tables = np.empty((p_count, ticks, n, snap.table.shape[1]))
            tables[i, j] = snap.table
            snaps.append(ObstacleSnapshot.from_table(tables[i, j]))
        accel[i] = a_y[int(s)], a_z[int(s)]
        periods.append(Period(times[i], states[i], snaps, accel[i]))
    assert tables is not None
    return Recording(sc, times, states, tables, accel, periods)


def default_controller(scenario: Scenario, solver: str | None = None) -> HierarchicalController:
    """The controller of resolved ``scenario`` (its own rates, the reactive reference), with
    QP backend ``solver`` instead of the default when given."""
    sc = reactive(scenario)
    if solver is not None:
        controller = sc.controller.model_copy(update={"solver": solver})
        sc = sc.model_copy(update={"controller": controller})
    return build(sc).controller


def paper_relaxation(scenario: Scenario) -> Scenario:
    """``scenario`` with ``relaxation: uniform`` (one shared slack per layer, the paper's):
    the relaxation the cvxpy baseline is written with. Its answers are checked against this
    controller; where barrier rows must give, the default prioritised relaxation solves
    another QP (per-row slacks in m/s²), so the two answers differ there by design."""
    position = scenario.controller.position.model_copy(update={"relaxation": "uniform"})
    return scenario.model_copy(
        update={"controller": scenario.controller.model_copy(update={"position": position})}
    )


def prepare_memory(memory: Array, accel: Array) -> None:
    """Before a timed unit: time may start again, the held virtual acceleration is
    ``accel``, both layers' status slots hold :data:`SENTINEL` (a solve overwrites them).
    The compiled driver does the same (:mod:`quadcbf.bench.compiled_timing`)."""
    memory[Memory.LAST_TIME] = -math.inf
    memory[Memory.ACCEL_Y] = accel[0]
    memory[Memory.ACCEL_Z] = accel[1]
    memory[Memory.POS_STATUS] = SENTINEL
    memory[Memory.ATT_STATUS] = SENTINEL


@dataclass
class Counts:
    """What the timed units did, counted: units, steps that ran the position layer, units
    whose position / attitude QP was solved, units that failed (errors or failed solves)."""

    units: int = 0
    position_updates: int = 0
    position_solved: int = 0
    attitude_solved: int = 0
    failed: int = 0

    def as_dict(self) -> dict[str, int]:
        """JSON-ready form."""
        return {
            "units": self.units,
            "position_updates": self.position_updates,
            "position_solved": self.position_solved,
            "attitude_solved": self.attitude_solved,
            "failed": self.failed,
        }


def python_unit(ctrl: HierarchicalController, kind: CallKind) -> Callable[[Period], object]:
    """The Python-facing timed unit of ``kind``: ``ctrl.step`` calls on a period."""
    part = kind.part
    if kind.ticks == 1:

        def one(p: Period) -> object:
            return ctrl.step(p.times[0], p.states[0], p.snapshots[0], part)

        return one
    ticks = kind.ticks

    def period(p: Period) -> object:
        out = [ctrl.step(p.times[0], p.states[0], p.snapshots[0], part)]
        for j in range(1, ticks):
            out.append(ctrl.step(p.times[j], p.states[j], p.snapshots[j]))
        return out

    return period


def time_python(
    ctrl: HierarchicalController, kind: CallKind, periods: Sequence[Period], repeats: int = 3
) -> tuple[Timing, Counts]:
    """Python-facing per-unit times of ``kind`` on ``periods`` and the counts of what each
    timed unit did (read from the controller's memory and the returned commands)."""
    counts = Counts()
    memory = ctrl.memory

    def prepare(p: Period) -> None:
        prepare_memory(memory, p.accel)

    def after(p: Period, result: object) -> None:
        commands = result if isinstance(result, list) else [result]
        counts.units += 1
        counts.position_updates += sum(
            int(c.memory[Memory.POSITION_UPDATED]) for c in commands if isinstance(c, Command)
        )
        counts.position_solved += int(memory[Memory.POS_STATUS] != SENTINEL)
        counts.attitude_solved += int(memory[Memory.ATT_STATUS] != SENTINEL)

    fn = python_unit(ctrl, kind)
    time_calls(fn, periods[: min(len(periods), 10)], prepare, warmup=1, repeats=0)
    times = time_calls(fn, periods, prepare, after, warmup=0, repeats=repeats)
    return summarize(times), counts


def time_compiled_kind(
    ctrl: HierarchicalController, kind: CallKind, rec: Recording, repeats: int = 3
) -> tuple[Timing, Counts]:
    """Compiled per-unit times of ``kind`` on ``rec`` and the same counts."""
    run = time_compiled(
        ctrl, _PART_CODES[kind.part], kind.ticks, rec.times, rec.states, rec.tables, rec.accel,
        warmup=1, repeats=repeats,
    )
    counts = Counts(
        units=int(run.times_us.size),
        position_updates=int(run.updates.sum()),
        position_solved=int(run.position_solved.sum()),
        attitude_solved=int(run.attitude_solved.sum()),
        failed=int(np.count_nonzero(run.errors)),
    )
    return summarize(run.times_us), counts


def cvxpy_unit(base: Any, kind: CallKind) -> Callable[[Period], object]:
    """The cvxpy baseline's timed unit of ``kind`` (the same work as ours)."""
    if kind.part == "position":
        return lambda p: base.position(p.times[0], p.states[0], p.snapshots[0])
    if kind.part == "attitude":
        return lambda p: base.attitude(p.times[0], p.states[0], p.snapshots[0], p.accel)
    if kind.ticks == 1:
        return lambda p: base.full(p.times[0], p.states[0], p.snapshots[0])
    ticks = kind.ticks

    def period(p: Period) -> object:
        first = base.full(p.times[0], p.states[0], p.snapshots[0])
        out = [first]
        for j in range(1, ticks):
            out.append(base.attitude(p.times[j], p.states[j], p.snapshots[j], first.a))
        return out

    return period


def time_cvxpy(
    base: Any, kind: CallKind, periods: Sequence[Period]
) -> tuple[Timing, Counts]:
    """The cvxpy baseline's per-unit times of ``kind``; failed solves are counted."""
    counts = Counts()

    def after(p: Period, result: Any) -> None:
        answers = result if isinstance(result, list) else [result]
        counts.units += 1
        counts.failed += int(any(not a.ok for a in answers))

    fn = cvxpy_unit(base, kind)
    with silenced():
        fn(periods[0])
        times = time_calls(fn, periods, None, after, warmup=0, repeats=1)
    return summarize(times), counts


def make_cvxpy_baseline(scenario: Scenario) -> Any:
    """The cvxpy baseline for resolved ``scenario``."""
    from quadcbf.bench.cvxpy_baseline import CvxpyHierarchicalController
    from quadcbf.scenarios.builder import make_arena
    from quadcbf.scenarios.builder import make_reference

    with silenced():
        return CvxpyHierarchicalController(
            scenario.controller, scenario.vehicle, make_reference(scenario),
            make_arena(scenario), len(scenario.obstacles),
        )


def agreement(
    ctrl: HierarchicalController, base: Any, periods: Sequence[Period]
) -> dict[str, float | int]:
    """Ours against the cvxpy baseline on ``periods``: the largest differences of the
    position layer's ``a``, and of ``u1``, ``u2`` of the attitude layer (on the recorded
    acceleration) and of the full step, over the samples where the baseline solved;
    ``failed``: samples where it did not."""
    da = du1 = du2 = 0.0
    failed = 0
    checked = 0
    with silenced():
        for p in periods:
            t, x, s = p.times[0], p.states[0], p.snapshots[0]
            prepare_memory(ctrl.memory, p.accel)
            ours_pos = ctrl.step(t, x, s, "position").a
            prepare_memory(ctrl.memory, p.accel)
            ours_att = ctrl.step(t, x, s, "attitude").u
            prepare_memory(ctrl.memory, p.accel)
            ours_full = ctrl.step(t, x, s, "full")
            theirs = (base.position(t, x, s), base.attitude(t, x, s, p.accel), base.full(t, x, s))
            if not all(a.ok for a in theirs):
                failed += 1
                continue
            checked += 1
            da = max(da, float(np.max(np.abs(theirs[0].a - ours_pos))))
            da = max(da, float(np.max(np.abs(theirs[2].a - ours_full.a))))
            for u_ours, u_theirs in ((ours_att, theirs[1].u), (ours_full.u, theirs[2].u)):
                du1 = max(du1, abs(float(u_theirs[0] - u_ours[0])))
                du2 = max(du2, abs(float(u_theirs[1] - u_ours[1])))
    return {
        "samples": checked,
        "failed": failed,
        "max_abs_diff_a": da,
        "max_abs_diff_u1": du1,
        "max_abs_diff_u2": du2,
    }


@dataclass
class LatencyRow:
    """One path and kind of call at one obstacle count."""

    call: str
    path: str
    obstacles: int
    timing: Timing
    counts: Counts
    does: str = ""
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "call": self.call,
            "path": self.path,
            "obstacles": self.obstacles,
            "does": self.does,
            **self.timing.as_dict(),
            **self.counts.as_dict(),
            "note": self.note,
        }


@dataclass
class BenchResult:
    """Everything ``quadcbf bench`` measured."""

    latency: list[LatencyRow] = field(default_factory=list)
    agreement: list[dict[str, Any]] = field(default_factory=list)
    peers: list[dict[str, Any]] = field(default_factory=list)
    throughput: list[dict[str, Any]] = field(default_factory=list)
    flight_loop: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    machine: dict[str, Any] = field(default_factory=dict)

    def find(self, call: str, path: str, obstacles: int) -> LatencyRow | None:
        """The row of ``call`` on ``path`` at ``obstacles``, if measured."""
        for r in self.latency:
            if (r.call, r.path, r.obstacles) == (call, path, obstacles):
                return r
        return None

    def ratios(self) -> list[dict[str, Any]]:
        """Per obstacle count and kind of call: cvxpy / ours (python-facing and compiled),
        ours python-facing / ours compiled, and peers / ours (python-facing position layer),
        from medians of this run."""
        out = []
        counts = sorted({r.obstacles for r in self.latency})
        for n in counts:
            for call in KIND_NAMES:
                py = self.find(call, PYTHON, n)
                co = self.find(call, COMPILED_PATH, n)
                cv = self.find(call, CVXPY, n)
                if py is None:
                    continue
                entry: dict[str, Any] = {"obstacles": n, "call": call}
                if cv is not None:
                    entry["cvxpy_over_python"] = cv.timing.median_us / py.timing.median_us
                    if co is not None:
                        entry["cvxpy_over_compiled"] = cv.timing.median_us / co.timing.median_us
                if co is not None:
                    entry["python_over_compiled"] = py.timing.median_us / co.timing.median_us
                for peer in self.peers:
                    if peer["obstacles"] == n and call == "position layer":
                        entry[f"cbfpy_{peer['backend']}_over_python"] = (
                            peer["median_us"] / py.timing.median_us
                        )
                out.append(entry)
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "machine": self.machine,
            "latency": [r.as_dict() for r in self.latency],
            "ratios": self.ratios(),
            "agreement": self.agreement,
            "peers": self.peers,
            "throughput": self.throughput,
            "flight_loop": self.flight_loop,
            "notes": self.notes,
        }


def machine_info() -> dict[str, Any]:
    """Where the numbers were taken."""

    def v(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "absent"

    return {
        "quadcbf": v("quadcbf"),
        "python": platform.python_version(),
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "numpy": np.__version__,
        "numba": v("numba"),
        "daqp": v("daqp"),
        "cvxpy": v("cvxpy"),
        "clarabel": v("clarabel"),
        "cbfpy": v("cbfpy"),
        "jax": v("jax"),
    }


def latency(
    counts: Sequence[int] = DEFAULT_COUNTS,
    samples: int = 200,
    backends: Sequence[str] | None = None,
    cvxpy: bool = True,
    cvxpy_samples: int = 30,
    repeats: int = 3,
    progress: Callable[[str], None] | None = None,
    result: BenchResult | None = None,
    peers: bool = True,
    peer_samples: int = 50,
) -> BenchResult:
    """Every row at every obstacle count (module docstring), into ``result``."""
    result = result if result is not None else BenchResult()
    if backends is None:
        backends = [
            b for b in available_backends() if b != COMPILED and b not in UNTIMED_BACKENDS
        ]

    def say(msg: str) -> None:
        if progress is not None:
            progress(msg)

    peer_ok = False
    if peers:
        from quadcbf.bench import peers as peer_mod

        peer_ok = peer_mod.cbfpy_available()
        if not peer_ok:
            result.notes.append(f"peers skipped: {peer_mod.INSTALL_HINT}")
    for n in counts:
        say(f"{n} obstacles: recording")
        rec = record(bench_scenario(n), samples)
        sc = rec.scenario
        kinds = call_kinds(rec.ticks)
        ctrl = default_controller(sc)
        for kind in kinds:
            say(f"{n} obstacles: {kind.name}, python-facing and compiled")
            timing, cnt = time_python(ctrl, kind, rec.periods, repeats)
            result.latency.append(LatencyRow(kind.name, PYTHON, n, timing, cnt, kind.does))
            timing, cnt = time_compiled_kind(ctrl, kind, rec, repeats)
            result.latency.append(LatencyRow(kind.name, COMPILED_PATH, n, timing, cnt, kind.does))
        if cvxpy:
            base = make_cvxpy_baseline(sc)
            subset = rec.periods[:cvxpy_samples]
            for kind in kinds:
                say(f"{n} obstacles: {kind.name}, cvxpy baseline")
                timing, cnt = time_cvxpy(base, kind, subset)
                note = f"{cnt.failed} failed solves" if cnt.failed else ""
                result.latency.append(LatencyRow(kind.name, CVXPY, n, timing, cnt, kind.does, note))
            say(f"{n} obstacles: cvxpy answers against ours")
            agree = agreement(default_controller(paper_relaxation(sc)), base,
                              rec.periods[: min(cvxpy_samples, 20)])
            result.agreement.append({"obstacles": n, **agree})
        full = kinds[2]
        for b in backends:
            say(f"{n} obstacles: full step, {b}")
            subset = rec.periods[: (cvxpy_samples if b in SLOW_BACKENDS else 60)]
            with silenced():
                other = default_controller(sc, solver=b)
                timing, cnt = time_python(other, full, subset, repeats=1)
            result.latency.append(
                LatencyRow(full.name, f"{PYTHON} [{b}]", n, timing, cnt, full.does)
            )
        if peer_ok:
            from quadcbf.bench import peers as peer_mod

            for backend in peer_mod.available_backends():
                say(f"{n} obstacles: cbfpy safety_filter ({backend})")
                try:
                    with silenced():
                        row = peer_mod.bench_rows(rec.head(peer_samples), backend=backend)
                except Exception as exc:  # a peer that fails leaves a note, not a crash
                    result.notes.append(f"cbfpy {backend} at {n} obstacles failed: {exc}")
                    continue
                result.peers.append(row)
    return result


def _one_trial(args: tuple[int, int, str]) -> tuple[str, int]:
    seed, n, engine = args
    from quadcbf.runner import run

    result = run(bench_scenario(n, seed=seed), engine=engine)
    return str(result.metrics["outcome"]), len(result.log)


def _warm_worker() -> None:
    from quadcbf.engine import warm_up

    warm_up()


def throughput(
    trials: int = 8, obstacles: int = 15, engine: str = "compiled", workers: int | None = None
) -> dict[str, Any]:
    """Trials per second and control steps per second over ``trials`` seeded trials of the
    ``obstacles``-obstacle, 10 s scenario on ``engine``, on a process pool of ``workers``
    (all cores) whose workers load the kernels before the clock starts (spawned, not
    forked, once JAX is loaded)."""
    workers = workers or os.cpu_count() or 1
    jobs = [(seed, obstacles, engine) for seed in range(trials)]
    # forking a process that has loaded JAX (the peers) is unsafe: spawn workers then
    context = multiprocessing.get_context("spawn" if "jax" in sys.modules else None)
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_warm_worker
    ) as pool:
        list(pool.map(_warm_worker_probe, range(workers)))
        start = time.perf_counter()
        results = list(pool.map(_one_trial, jobs))
        wall = time.perf_counter() - start
    steps = sum(n for _, n in results)
    return {
        "engine": engine,
        "trials": trials,
        "obstacles": obstacles,
        "workers": workers,
        "wall_s": wall,
        "trials_per_s": trials / wall,
        "control_steps_per_s": steps / wall,
        "outcomes": {o: sum(1 for r, _ in results if r == o) for o in {r for r, _ in results}},
        "projected_1000_trials_s": 1000 * wall / trials,
    }


def _warm_worker_probe(_: int) -> int:
    return os.getpid()


def flight_loop(obstacles: int = 15, flights: int = 3, duration: float = 10.0) -> dict[str, Any]:
    """The compiled flight loop's cost per control tick on the ``obstacles``-obstacle
    scenario: the median of the logged ``step_time`` (the controller step inside the loop,
    natural steps: the position layer every 10th tick) and the wall time per tick of whole
    flights (controller, obstacle motion, RK4 plant, log; the flight's construction left
    out), best of ``flights``."""
    from quadcbf.engine import run_flight
    from quadcbf.engine import warm_up

    warm_up()
    walls = []
    step_times: list[float] = []
    ticks = 0
    for seed in range(flights):
        sc = resolve(bench_scenario(obstacles, duration=duration, seed=seed))
        setup = build(sc)
        x0 = sc.start_state()
        start = time.perf_counter()
        log = run_flight(setup.simulator, x0, "compiled").log
        walls.append((time.perf_counter() - start) / len(log))
        step_times.extend(np.asarray(log["step_time"], dtype=float).tolist())
        ticks += len(log)
    return {
        "engine": "compiled",
        "obstacles": obstacles,
        "flights": flights,
        "ticks": ticks,
        "step_time_median_us": float(np.nanmedian(step_times) * 1e6),
        "step_time_p90_us": float(np.nanpercentile(step_times, 90) * 1e6),
        "wall_per_tick_us": float(min(walls) * 1e6),
    }
