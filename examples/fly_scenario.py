"""Fly a built-in scenario and print its metrics.

    python examples/fly_scenario.py [--scenario tuned] [--duration 30] [--out runs/example]
"""

from __future__ import annotations

import argparse

from quadcbf import load_scenario, run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", default="tuned")
    parser.add_argument("--duration", type=float, default=None, help="seconds of flight")
    parser.add_argument("--out", default=None, help="also write the run folder here")
    args = parser.parse_args()
    overrides = [] if args.duration is None else [f"duration={args.duration}"]
    result = run(load_scenario(args.scenario, overrides))
    m = result.metrics
    print(f"{args.scenario}: {m['outcome']} after {result.simulation.t_end:.2f} s "
          f"({result.engine} engine)")
    print(f"  smallest clearance to an obstacle: {m['min_clearance_m']:.3f} m")
    if args.out:
        print(f"  written to {result.write(args.out, force=True)}")


if __name__ == "__main__":
    main()
