"""Planner time per replan at 15 movers + 12 static obstacles (median over 40 replans).

Run: .venv/bin/python docs/experiments/planner_replan_bench.py  (add any argument: profile)."""
import cProfile
import os
import pstats
import sys
import tempfile
import time

import numpy as np
from quadcbf.scenarios import load_scenario, resolve, validate
from quadcbf.scenarios.build import make_reference

dyn = resolve(load_scenario("dynamic15", ["seed=3"]))
dense = resolve(load_scenario("dense12", ["seed=3"]))
data = dyn.model_dump(mode="json")
data["obstacles"] = [o.model_dump(mode="json") for o in dyn.obstacles] + [
    o.model_dump(mode="json") for o in dense.obstacles]
data["random_obstacles"] = None
data["planner"] = {"kind": "grid_astar"}
s = validate(data)
ref = make_reference(s)
print(len(ref.movers), "movers", len(ref.world.shapes), "static")
rng = np.random.default_rng(0)
times = []
def go():
    for k in range(40):
        t = 0.5 * k
        p = ref.start + (ref.goal - ref.start) * (k / 40) + rng.normal(0, 0.2, 2)
        if ref.grid.nearest_free(p) is None: continue
        t0 = time.perf_counter(); ref._replan(t, p, "conflict"); times.append(time.perf_counter() - t0)
if len(sys.argv) > 1:
    profile_file = os.path.join(tempfile.gettempdir(), "planner_replan.prof")
    cProfile.run("go()", profile_file)
    pstats.Stats(profile_file).sort_stats("cumulative").print_stats(25)
else:
    go()
print("replan ms p50 %.1f  p90 %.1f max %.1f" % tuple(np.percentile(np.array(times) * 1e3, [50, 90, 100])))
