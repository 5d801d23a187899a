"""Time a flight against many moving obstacles (issue 13, docs/performance.md "Scale").

``python scripts/flight_10k.py [N] [duration] [engine]`` (defaults 10000, 3, compiled):
``dynamic15`` with N small moving discs in a 90 m square arena; prints the field's
generation time and the time of ``quadcbf.run`` (construction + fly + metrics), after one
untimed run of the same scenario (so numba's cached kernels are loaded, not timed).
"""

from __future__ import annotations

import sys
import time

from quadcbf.runner import run
from quadcbf.scenarios import load_scenario, resolve

n = int(sys.argv[1]) if len(sys.argv) > 1 else 10000
duration = sys.argv[2] if len(sys.argv) > 2 else "3"
engine = sys.argv[3] if len(sys.argv) > 3 else "compiled"
t0 = time.perf_counter()
scenario = resolve(load_scenario("dynamic15", [
    f"random_obstacles.count={n}", "random_obstacles.radius=[0.02, 0.05]",
    "random_obstacles.clearance=0.3", f"duration={duration}", "arena.y_min=-40",
    "arena.y_max=50", "arena.z_min=-40", "arena.z_max=50", "planner.kind=none",
]))
t1 = time.perf_counter()
run(scenario, engine=engine)  # untimed: loads the compiled kernels
t_run = time.perf_counter()
result = run(scenario, engine=engine)
t2 = time.perf_counter()
print(f"field {t1 - t0:.2f} s; run ({engine}) {t2 - t_run:.2f} s, "
      f"{(t2 - t_run) / len(result.log) * 1e6:.0f} µs a step; {len(result.log)} steps; "
      f"per-obstacle log columns {result.log['obs_y'].shape[1]}; "
      f"min clearance {result.metrics['min_clearance_m']:.3f} m; {result.metrics['outcome']}")
