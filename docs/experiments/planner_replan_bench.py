"""Planner time per replan at 15 movers + 12 static obstacles (medians over 40 calls each).

Rows: a plan from the vehicle's position (the one plan most pursuit flights make), a
conflict replan (``tracking: time_law``: the candidates of ``conflict_rule: keep``
with their space-time checks and time laws), an escape replan (the search round a taboo
disc and the movers' predicted discs, the replan the default ``pursuit`` makes when the
vehicle stalls), one pursuit update (the carrot, every 50 ms of flight), and the baseline
measured in the same run: one scipy Dijkstra over the static grid (``Grid.cost_to_go``).

Run: .venv/bin/python docs/experiments/planner_replan_bench.py  (add ``profile``: cProfile)."""
import cProfile
import os
import pstats
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np
from quadcbf.scenarios import load_scenario, resolve, validate
from quadcbf.scenarios.builder import make_reference

dyn = resolve(load_scenario("dynamic15", ["seed=3"]))
dense = resolve(load_scenario("dense12", ["seed=3"]))
data = dyn.model_dump(mode="json")
data["obstacles"] = [o.model_dump(mode="json") for o in dyn.obstacles] + [
    o.model_dump(mode="json") for o in dense.obstacles]
data["random_obstacles"] = None
REFERENCES = {
    tracking: make_reference(validate({**data, "planner": {"kind": "grid_astar",
                                                           "tracking": tracking}}))
    for tracking in ("time_law", "pursuit")
}
ref = REFERENCES["time_law"]
print(len(ref.movers), "movers", len(ref.world.shapes), "static")


def states(k: int) -> tuple[float, np.ndarray]:
    """The k-th of 40 states along the start-goal diagonal (t, position), seeded."""
    rng = np.random.default_rng(k)
    p = ref.start + (ref.goal - ref.start) * (k / 40) + rng.normal(0, 0.2, 2)
    return 0.5 * k, p


def timed(call: Callable[[float, np.ndarray], object]) -> np.ndarray:
    out = []
    for k in range(40):
        t, p = states(k)
        if ref.grid.nearest_free(p) is None:
            continue
        started = time.perf_counter()
        call(t, p)
        out.append(time.perf_counter() - started)
    return np.array(out)


def conflict(t: float, p: np.ndarray) -> None:
    r = REFERENCES["time_law"]
    if r.plan is None:
        r._replan(t, p, "initial")
    r._resolve_conflict(t, p)


def initial(t: float, p: np.ndarray) -> None:
    REFERENCES["pursuit"]._replan(t, p, "initial")


def escape(t: float, p: np.ndarray) -> None:
    r = REFERENCES["pursuit"]
    r._replan(t, p, "escape", [p + (r.goal - p) / np.linalg.norm(r.goal - p)])


def pursue(t: float, p: np.ndarray) -> None:
    r = REFERENCES["pursuit"]
    r._pursue(t, p)


def dijkstra(t: float, p: np.ndarray) -> None:
    ref.grid.cost_to_go(ref.goal)


def main() -> None:
    REFERENCES["pursuit"]._replan(0.0, ref.start, "initial")
    rows = {"baseline: one Dijkstra over the static grid": timed(dijkstra),
            "plan from p (pursuit: the initial plan)": timed(initial),
            "conflict replan (time_law, keep)": timed(conflict),
            "escape replan (pursuit's stall)": timed(escape),
            "pursuit update (every 50 ms)": timed(pursue)}
    base = float(np.median(rows["baseline: one Dijkstra over the static grid"]))
    for name, times in rows.items():
        p50, p90, worst = np.percentile(times * 1e3, [50, 90, 100])
        print(f"{name:<46} p50 {p50:6.2f} ms  p90 {p90:6.2f}  max {worst:6.2f}  "
              f"x{np.median(times) / base:5.2f} of the baseline  ({len(times)} calls)")


if len(sys.argv) > 1:
    profile_file = os.path.join(tempfile.gettempdir(), "planner_replan.prof")
    cProfile.run("main()", profile_file)
    pstats.Stats(profile_file).sort_stats("cumulative").print_stats(25)
else:
    main()
