"""Control-step time per tick inside the compiled flight (docs/performance.md, "After the
v0.2 merges"): the per-tick minimum of the log's ``step_time``, ``solve_time_o`` and
``solve_time_p`` over N flights (flights are deterministic, so the minimum removes
preemption on a shared machine), averaged over the ticks.

Usage: python scripts/flight_step_time.py [new|old] tuned,dense12,dynamic15 [N]
``new``: this tree, ``run(..., engine="compiled")`` with ``relaxation=uniform`` and
``backup=brake`` (v0.1.0's flights); ``old``: v0.1.0's ``quadcbf.fast.run_fast`` (run with
``PYTHONPATH=<v0.1.0>/src``).
"""

from __future__ import annotations

import sys

import numpy as np

from quadcbf.scenarios import load_scenario


def columns(which: str, name: str) -> np.ndarray:
    if which == "old":
        from quadcbf.fast import run_fast  # type: ignore[import-not-found]

        log = run_fast(load_scenario(name)).log
    else:
        from quadcbf.runner import run

        scenario = load_scenario(name, ["controller.position.relaxation=uniform",
                                        "controller.position.backup=brake",
                                        "planner.kind=none"])
        log = run(scenario, engine="compiled").log
    names = ("step_time", "solve_time_o", "solve_time_p")
    return np.stack([np.asarray(log[c], float) for c in names])


def main() -> None:
    which = sys.argv[1] if len(sys.argv) > 1 else "new"
    names = (sys.argv[2] if len(sys.argv) > 2 else "tuned,dense12,dynamic15").split(",")
    reps = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    for name in names:
        best = np.min(np.stack([columns(which, name) for _ in range(reps)]), axis=0)
        ticks = best.shape[1]
        print(
            f"{which} {name}: control step {np.mean(best[0]) * 1e6:.2f} us/tick, attitude solve "
            f"{np.mean(best[1]) * 1e6:.2f}, position solve {np.nansum(best[2]) / ticks * 1e6:.2f}"
            f" (per-tick min of {reps})"
        )


if __name__ == "__main__":
    main()
