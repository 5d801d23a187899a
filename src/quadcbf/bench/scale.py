"""The controller step against many obstacles, with and without the spatial index (issue 13).

``python -m quadcbf.bench.scale [--counts 10 100 1000 10000] [--repeats 200]`` builds the
``dynamic15`` controller, puts ``N`` obstacles (seeded: uniform over a square whose side
grows as ``sqrt(N)``, so the local density is fixed, moving at up to 1 m/s) around the
vehicle, and times :func:`quadcbf.kernels.step.control_step` with ``StepPart.FULL`` (rows,
position QP, mapping, attitude QP) in compiled code, ``repeats`` times at each of a few
seeded states; it prints the median µs per step with ``Flag.SPATIAL_INDEX`` off and on and
checks that both give the same answer.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from numba import njit

from quadcbf.controllers import HierarchicalController
from quadcbf.kernels.layout import Flag, Memory, StepPart
from quadcbf.kernels.step import control_step
from quadcbf.scenarios import load_scenario, resolve
from quadcbf.scenarios.build import make_arena, make_reference
from quadcbf.world.obstacles import ObstacleSnapshot

DENSITY = 0.25  # obstacles per m²


@njit(cache=True, error_model="numpy")
def _loop(x, table, params, flags, memory, scratch_f, scratch_i, repeats):  # type: ignore[no-untyped-def]
    errors = 0
    for _ in range(repeats):
        memory[Memory.LAST_TIME] = -math.inf
        memory[Memory.STEP_PART] = StepPart.FULL.value
        errors += control_step(0.0, x, table, params, flags, memory, scratch_f, scratch_i)
    return errors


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


def measure(n: int, index: bool, repeats: int, states: int = 5) -> tuple[float, np.ndarray]:
    """(median µs per full step, the answers ``a`` at each state)."""
    scenario = resolve(load_scenario("dynamic15", ["arena.y_min=-1000", "arena.y_max=1000",
                                                   "arena.z_min=-1000", "arena.z_max=1000",
                                                   "planner.kind=none"]))
    ctrl = HierarchicalController(scenario.controller, scenario.vehicle,
                                  make_reference(scenario), make_arena(scenario),
                                  scenario.rates)
    ctrl.ensure_capacity(n)
    ctrl.flags[Flag.SPATIAL_INDEX] = 1 if index else 0
    table = field(n, 7)
    rng = np.random.default_rng(3)
    times, answers = [], []
    for _ in range(states):
        x = np.array([5.0, rng.normal(0, 1), 5.0, rng.normal(0, 1), 0.0, 0.0])
        _loop(x, table, ctrl.params, ctrl.flags, ctrl.memory, ctrl.scratch_f, ctrl.scratch_i, 3)
        answers.append([ctrl.memory[Memory.ACCEL_Y], ctrl.memory[Memory.ACCEL_Z]])
        started = time.perf_counter()
        errors = _loop(x, table, ctrl.params, ctrl.flags, ctrl.memory, ctrl.scratch_f,
                       ctrl.scratch_i, repeats)
        times.append((time.perf_counter() - started) / repeats * 1e6)
        assert errors == 0
    return float(np.median(times)), np.array(answers)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[10, 100, 1000, 10000])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args(argv)
    print(f"{'N':>7} {'off µs':>9} {'index µs':>9} {'ratio':>6}  same answer")
    for n in args.counts:
        off, a_off = measure(n, False, args.repeats)
        on, a_on = measure(n, True, args.repeats)
        print(f"{n:>7} {off:9.2f} {on:9.2f} {off / on:6.2f}  {np.array_equal(a_off, a_on)}")


if __name__ == "__main__":
    main()
