"""The controller step against many obstacles, with and without the near set (issue 13).

``python -m quadcbf.bench.scale [--counts 15 100 1000 10000]`` prints the scaling curve
below for the given counts (``quadcbf bench --scaling`` adds 10⁵ and the point-cloud row).
The obstacles of a count ``N`` are seeded discs uniform over a square whose side grows as
``sqrt(N)`` around the vehicle, so the local density is fixed (:func:`field`).

The scaling curve: the full step *as flown* among 15 …
10⁵ moving (constant velocity) and static discs at that fixed density. Each call is what a
compiled flight whose log keeps no per-obstacle column does at a position update
(:func:`quadcbf.kernels.flight.sample_and_step`): the obstacles' motion laws evaluated
where they can matter, the full step on the near set (or the whole table when its proof
does not cover it), at times ``period`` apart with the vehicle held at a seeded state. The
grid of the near set is binned before the first call, as a flight does at its start; its
re-binning (one pass over the table, due every ``REBIN_CELLS`` cells of drift) is timed on
its own and spread over the position updates between two of them (the *amortised* step).
Beside it, the same calls with the near set off (every motion law, every row). The growth
exponent is fitted to ``log(amortised step)`` against ``log N`` from 10³ obstacles up; a
point-cloud row times the same calls among one ``forest_lidar`` scan's points (static discs).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from quadcbf.controllers import HierarchicalController
from quadcbf.kernels import clock
from quadcbf.kernels import near
from quadcbf.kernels.flight import rebin_grid
from quadcbf.kernels.flight import sample_and_step
from quadcbf.kernels.flight import start_grid
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import MotionKind
from quadcbf.kernels.layout import NearSet
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import StepPart
from quadcbf.kernels.motion import MPAR_WIDTH
from quadcbf.kernels.regions import views
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_obstacles
from quadcbf.scenarios.builder import make_reference
from quadcbf.world.obstacles import ObstacleSnapshot

DENSITY = 0.25  # obstacles per m²


def field(n: int, seed: int, moving: bool = True) -> np.ndarray:
    """``n`` small discs at fixed density around (5, 5), clear of the vehicle at (5, 5)."""
    rng = np.random.default_rng(seed)
    side = math.sqrt(n / DENSITY)
    position = rng.uniform(-side / 2, side / 2, (n, 2)) + 5.0
    near = np.hypot(position[:, 0] - 5.0, position[:, 1] - 5.0) < 0.6
    position[near] += 1.0
    velocity = rng.uniform(-0.7, 0.7, (n, 2)) if moving else np.zeros((n, 2))
    return ObstacleSnapshot(position, velocity, np.zeros((n, 2)),
                            radius=rng.uniform(0.05, 0.2, n)).table


def _controller(capacity: int, near_set: NearSet) -> HierarchicalController:
    """The ``dynamic15`` controller in a 2 km arena (no wall binds), the planner off."""
    scenario = resolve(load_scenario("dynamic15", ["arena.y_min=-1000", "arena.y_max=1000",
                                                   "arena.z_min=-1000", "arena.z_max=1000",
                                                   "planner.kind=none"]))
    ctrl = HierarchicalController(scenario.controller, scenario.vehicle,
                                  make_reference(scenario), make_arena(scenario),
                                  scenario.rates)
    ctrl.ensure_capacity(capacity)
    ctrl.flags[Flag.NEAR_SET] = near_set
    return ctrl


#: the scaling curve's obstacle counts (``quadcbf bench --scaling``)
SCALING_COUNTS = (15, 100, 1000, 10000, 100000)
#: the growth exponent is fitted over the counts from this one up
EXPONENT_FROM = 1000
#: untimed calls before the timed ones at each state (the first evaluates every mover)
WARM_UP_CALLS = 3


@njit(cache=True, error_model="numpy")
def _flown(t0, x, table, kind, mpar, wp_pts, wp_len, wp_cum, params, flags, memory, scratch_f, scratch_i, calls, period, answers, spent):  # type: ignore[no-untyped-def]  # noqa: E501
    """``calls`` full steps as flown (:func:`sample_and_step`) at ``t0 + i period`` from
    state ``x``; the answer ``a`` of each into ``answers``, the cycles of each (when the
    cycle counter is there) into ``spent``. Returns the number of refused steps."""
    r = views(scratch_f, scratch_i)
    reach = math.inf
    errors = 0
    for i in range(calls):
        started = clock.cycles() if clock.AVAILABLE else 0
        memory[Memory.STEP_PART] = StepPart.FULL.value
        error, reach, _ = sample_and_step(t0 + i * period, x, params, flags, memory, r, kind,
                                          mpar, wp_pts, wp_len, wp_cum, table, reach, 0.0)
        if clock.AVAILABLE:
            spent[i] = clock.cycles() - started
        errors += error != 0
        answers[i, 0] = memory[Memory.ACCEL_Y]
        answers[i, 1] = memory[Memory.ACCEL_Z]
    return errors


@njit(cache=True, error_model="numpy")
def _bin(t, table, kind, mpar, wp_pts, wp_len, wp_cum, params, flags, scratch_f, scratch_i):  # type: ignore[no-untyped-def]
    """The grid binned at ``t`` as a flight bins it at its start."""
    start_grid(t, kind, mpar, wp_pts, wp_len, wp_cum, table, params, flags,
               views(scratch_f, scratch_i))


@njit(cache=True, error_model="numpy")
def _rebin(t, table, kind, mpar, wp_pts, wp_len, wp_cum, scratch_f, scratch_i):  # type: ignore[no-untyped-def]
    """The built grid binned again at ``t`` as a flight re-bins it (:func:`rebin_grid`)."""
    rebin_grid(t, kind, mpar, wp_pts, wp_len, wp_cum, table, views(scratch_f, scratch_i))


def laws(table: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The motion laws of :func:`field`'s table: constant velocity from ``t = 0`` (static
    where the velocity is zero)."""
    n = table.shape[0]
    kind = np.full(n, MotionKind.STATIC.value, dtype=np.int64)
    mpar = np.zeros((n, MPAR_WIDTH))
    mpar[:, :2] = table[:, [Obstacle.CENTRE_Y, Obstacle.CENTRE_Z]]
    velocity = table[:, [Obstacle.VELOCITY_Y, Obstacle.VELOCITY_Z]]
    moving = np.any(velocity != 0.0, axis=1)
    kind[moving] = MotionKind.CONSTANT_VELOCITY.value
    mpar[moving, 2:4] = velocity[moving]
    return kind, mpar


@dataclass(frozen=True)
class FlownSteps:
    """What :func:`time_flown` measured."""

    median_us: float  # the median call (µs)
    mean_us: float  # the mean call (µs)
    answers: np.ndarray  # the answer ``a`` of every call, state by state
    rebin_us: float  # one re-binning of the grid (µs; 0: no grid)
    updates_per_rebin: float  # position updates between two re-binnings (0: never)


#: timed calls per state with the near set on (its cost does not grow with the table)
NEAR_CALLS = 100
#: the seconds between the first calls at two states
STATE_STRIDE = (WARM_UP_CALLS + NEAR_CALLS) * 0.01


def time_flown(table: np.ndarray, centre: tuple[float, float], near_set: NearSet,
               calls: int, states: int = 5, period: float = 0.01) -> FlownSteps:
    """``calls`` full steps as flown (module docstring) among ``table``'s obstacles moving
    by :func:`laws`, at each of ``states`` seeded states at ``centre`` (velocities ~ N(0,
    1) m/s) from ``t = state · STATE_STRIDE``, after ``WARM_UP_CALLS`` untimed ones; and
    the grid's re-binning timed alone."""
    ctrl = _controller(table.shape[0], near_set)
    kind, mpar = laws(table)
    flown = table.copy()
    wp_pts, wp_len, wp_cum = np.zeros((1, 2)), np.zeros(1), np.zeros(1)
    seconds_per_cycle = clock.seconds_per_cycle() if clock.AVAILABLE else math.nan
    rng = np.random.default_rng(3)
    per_call: list[float] = []
    answers: list[np.ndarray] = []
    for s in range(states):
        x = np.array([centre[0], rng.normal(0, 1), centre[1], rng.normal(0, 1), 0.0, 0.0])
        t0 = s * STATE_STRIDE
        _bin(t0, flown, kind, mpar, wp_pts, wp_len, wp_cum, ctrl.params, ctrl.flags,
             ctrl.scratch_f, ctrl.scratch_i)
        a = np.zeros((WARM_UP_CALLS + calls, 2))
        spent = np.zeros(WARM_UP_CALLS + calls, dtype=np.int64)
        started = time.perf_counter()
        errors = _flown(t0, x, flown, kind, mpar, wp_pts, wp_len, wp_cum, ctrl.params,
                        ctrl.flags, ctrl.memory, ctrl.scratch_f, ctrl.scratch_i,
                        WARM_UP_CALLS + calls, period, a, spent)
        elapsed = time.perf_counter() - started
        if errors:
            raise RuntimeError(f"bench.scale: the step refused its input ({errors})")
        if clock.AVAILABLE:
            per_call.extend(spent[WARM_UP_CALLS:] * seconds_per_cycle * 1e6)
        else:
            per_call.extend([elapsed / (WARM_UP_CALLS + calls) * 1e6] * calls)
        answers.append(a[WARM_UP_CALLS:])
    rebin_us, per_rebin = 0.0, 0.0
    r = ctrl.regions
    speed = float(r.grid_real[near.GRID_SPEED])
    if near_set != NearSet.OFF and r.grid_shape[0] != 0 and speed > 0.0:
        times = []
        for _ in range(5):
            started = time.perf_counter()
            _rebin(0.0, flown, kind, mpar, wp_pts, wp_len, wp_cum, ctrl.scratch_f,
                   ctrl.scratch_i)
            times.append((time.perf_counter() - started) * 1e6)
        rebin_us = float(np.median(times))
        per_rebin = near.REBIN_CELLS * float(r.grid_real[near.GRID_CELL]) / speed / period
    near.clear_grid(r)
    return FlownSteps(float(np.median(per_call)), float(np.mean(per_call)),
                      np.concatenate(answers), rebin_us, per_rebin)


@dataclass(frozen=True)
class ScalingRow:
    """One point of the scaling curve: the median full step among ``obstacles`` discs as
    flown (the near set on), the grid's re-binning and how many position updates it is
    spread over (moving tables), and the same calls with the near set off, in one run."""

    obstacles: int
    moving: bool
    step_us: float
    whole_table_us: float
    rebin_us: float = 0.0
    updates_per_rebin: float = 0.0  # 0: never re-binned

    @property
    def amortised_us(self) -> float:
        """The median step plus its share of the re-binning."""
        if self.updates_per_rebin <= 0.0:
            return self.step_us
        return self.step_us + self.rebin_us / self.updates_per_rebin


def repeats_for(n: int, budget_steps: float = 2e6) -> int:
    """Timed repeats per state at ``n`` obstacles: about ``budget_steps`` obstacle-steps,
    between 5 and 400."""
    return int(min(400, max(5, budget_steps // max(n, 1))))


def scaling(counts: tuple[int, ...] = SCALING_COUNTS) -> list[ScalingRow]:
    """The full step's median as flown (``NearSet.NEAR_VALUES``) against the obstacle count,
    moving and static, at the fixed density of :func:`field`, beside the same calls with
    the near set off; both give the same answers (checked)."""
    rows = []
    for moving in (True, False):
        for n in counts:
            table = field(n, 7, moving)
            calls = min(NEAR_CALLS, repeats_for(n))
            on = time_flown(table, (5.0, 5.0), NearSet.NEAR_VALUES, NEAR_CALLS)
            off = time_flown(table, (5.0, 5.0), NearSet.OFF, calls)
            # the same calls (each state's first ones) give the same answers
            first = on.answers.reshape(-1, NEAR_CALLS, 2)[:, :calls]
            if not np.array_equal(first, off.answers.reshape(-1, calls, 2)):
                raise RuntimeError(f"bench.scale: the near set changed the answer at N = {n}")
            rows.append(ScalingRow(n, moving, on.median_us, off.median_us, on.rebin_us,
                                   on.updates_per_rebin))
    return rows


def growth_exponent(rows: list[ScalingRow], moving: bool,
                    low: int = EXPONENT_FROM) -> float | None:
    """The least-squares slope ``k`` of ``log(amortised step) = k log(N) + b`` over the rows
    of ``moving`` with ``N >= low`` (``None`` with fewer than two such counts)."""
    points = [(r.obstacles, r.amortised_us) for r in rows
              if r.moving == moving and r.obstacles >= low]
    if len(points) < 2:
        return None
    n, step = np.log(np.array(points, dtype=float)).T
    return float(np.polyfit(n, step, 1)[0])


@dataclass(frozen=True)
class PointCloudRow:
    """The full step among one lidar scan's points (each a static disc)."""

    scenario: str
    points: int
    point_radius: float
    step_us: float


def point_cloud(name: str = "forest_lidar") -> PointCloudRow:
    """One scan of scenario ``name``'s lidar from its start, over its true obstacles at
    ``t = 0``, heading ``+y``; the full step timed among the scan's points with the vehicle
    at the start."""
    from quadcbf.scanned import make_lidar

    scenario = resolve(load_scenario(name))
    if scenario.sensor is None:
        raise ValueError(f"bench.scale: scenario '{name}' has no sensor: block")
    lidar = make_lidar(scenario.sensor, scenario.seed)
    arena = scenario.arena
    truth = make_obstacles(scenario).at(0.0).table
    start = (float(scenario.start[0]), float(scenario.start[1]))
    points = lidar.scan(start, truth, 0.0, (arena.y_min, arena.y_max, arena.z_min, arena.z_max))
    table = lidar.snapshot(points).table
    step = time_flown(table, start, NearSet.NEAR_VALUES, NEAR_CALLS)
    return PointCloudRow(name, int(table.shape[0]), lidar.point_radius, step.median_us)


def format_scaling(rows: list[ScalingRow], cloud: PointCloudRow | None) -> str:
    """The scaling curve's table, its fitted exponents and the point-cloud row."""
    counts = sorted({r.obstacles for r in rows})
    by = {(r.obstacles, r.moving): r for r in rows}
    lines = [f"  {'N':>7}  {'moving µs':>10}  {'re-bin µs':>10}  {'every':>6}  "
             f"{'amortised':>10}  {'near off':>10}  {'ratio':>6}  "
             f"{'static µs':>10}  {'near off':>10}  {'ratio':>6}"]
    for n in counts:
        moving, static = by.get((n, True)), by.get((n, False))
        cells = []
        if moving is None:
            cells.append(f"{'—':>10}  {'—':>10}  {'—':>6}  {'—':>10}  {'—':>10}  {'—':>6}")
        else:
            every = f"{moving.updates_per_rebin:6.0f}" if moving.updates_per_rebin else \
                f"{'never':>6}"
            cells.append(f"{moving.step_us:10.2f}  {moving.rebin_us:10.1f}  {every}  "
                         f"{moving.amortised_us:10.2f}  {moving.whole_table_us:10.2f}  "
                         f"{moving.whole_table_us / moving.amortised_us:6.1f}")
        if static is None:
            cells.append(f"{'—':>10}  {'—':>10}  {'—':>6}")
        else:
            cells.append(f"{static.step_us:10.2f}  {static.whole_table_us:10.2f}  "
                         f"{static.whole_table_us / static.step_us:6.1f}")
        lines.append(f"  {n:>7}  {cells[0]}  {cells[1]}")
    lines.append("  (moving: the median call; the grid's re-binning, timed alone, falls due every "
                 "'every' position updates; amortised = median + re-bin / every)")
    for moving_rows in (True, False):
        k = growth_exponent(rows, moving_rows)
        what = "moving (amortised)" if moving_rows else "static"
        fitted = f"{k:.2f}" if k is not None else "— (fewer than two counts)"
        lines.append(f"  growth exponent, {what}, N >= {EXPONENT_FROM}: {fitted}")
    if cloud is not None:
        lines.append(
            f"  point cloud: one {cloud.scenario} scan, {cloud.points} points "
            f"(discs of {cloud.point_radius} m): full step {cloud.step_us:.2f} µs"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[15, 100, 1000, 10000])
    args = parser.parse_args(argv)
    print(format_scaling(scaling(tuple(args.counts)), None))


if __name__ == "__main__":
    main()
