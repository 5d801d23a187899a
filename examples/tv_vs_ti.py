"""The paper's key comparison: the time-varying CBF against the time-invariant baseline on
`crossing` (an obstacle crosses the path), the same scenario with one setting changed.

    python examples/tv_vs_ti.py [--duration 30]
"""

from __future__ import annotations

import argparse

from quadcbf import load_scenario, run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=None, help="seconds of flight")
    args = parser.parse_args()
    base = [] if args.duration is None else [f"duration={args.duration}"]
    for label, barrier in (("TV-CBF", "time_varying"), ("TI-CBF", "time_invariant")):
        scenario = load_scenario(
            "crossing", [*base, f"controller.position.obstacle_barrier={barrier}"]
        )
        m = run(scenario).metrics
        print(f"{label}: {m['outcome']:<13} smallest clearance {m['min_clearance_m']:+.3f} m")


if __name__ == "__main__":
    main()
