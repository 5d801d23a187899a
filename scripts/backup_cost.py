"""Cost of one backup decision (``kernels/escape.py``, docs/maths.md "The backup manoeuvre"):
20 seeded states with 1 and with 15 obstacles within reach, each timed over 20 repeats once
compiled, in two cases: ``answer`` (the relaxed QP's answer challenged: the test of its
continuations, and the search when none keeps the margin) and ``search`` (no answer: the
whole two-piece search, as after a failed relaxed QP). Prints the median and the largest
time per decision (µs), and in how many of the states the answer stood. Wall-clock:
machine- and load-dependent.

Usage: python scripts/backup_cost.py
"""

from __future__ import annotations

import time

import numpy as np

from quadcbf.controllers import HierarchicalController
from quadcbf.kernels import escape
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios.builder import make_arena, make_reference
from quadcbf.world.obstacles import ObstacleSnapshot


def main() -> None:
    scenario = load_scenario("tuned", ["controller.position.backup=escape", "planner.kind=none"])
    ctrl = HierarchicalController(scenario.controller, scenario.vehicle,
                                  make_reference(scenario), make_arena(scenario), scenario.rates)
    rng = np.random.default_rng(0)
    for count, with_answer in ((1, True), (15, True), (1, False), (15, False)):
        times = []
        stood = 0
        for _ in range(20):
            x = np.array([5.0, rng.uniform(-1, 1), 5.0, rng.uniform(-1, 1), 0.0, 0.0])
            snap = ObstacleSnapshot(position=rng.uniform(4, 6, (count, 2)),
                                    velocity=rng.uniform(-1, 1, (count, 2)),
                                    acceleration=np.zeros((count, 2)),
                                    radius=np.full(count, 0.3))
            memory = ctrl.memory.copy()
            choice = escape.backup(x, snap.table, ctrl.params, ctrl.flags, memory, with_answer)[1]
            stood += with_answer and choice == 0
            started = time.perf_counter()
            for _ in range(20):
                escape.backup(x, snap.table, ctrl.params, ctrl.flags, memory, with_answer)
            times.append((time.perf_counter() - started) / 20 * 1e6)
        case = f"answer (stood in {stood}/20)" if with_answer else "search"
        print(f"{count:>2} obstacles, {case}: median {np.median(times):.0f} us, "
              f"max {np.max(times):.0f} us")


if __name__ == "__main__":
    main()
