"""``quadcbf bench``: print the latency and throughput tables, optionally write JSON."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from quadcbf.errors import QuadcbfError


def _counts(text: str) -> tuple[int, ...]:
    try:
        counts = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise QuadcbfError(
            f"--counts: '{text}' is not a comma-separated list of integers"
        ) from None
    if not counts or any(c < 1 or c > 2000 for c in counts):
        raise QuadcbfError("--counts: each obstacle count must be between 1 and 2000")
    return counts


def format_latency(rows: list[Any]) -> str:
    """The latency table: one line per path and obstacle count."""
    lines = [f"{'obstacles':>9}  {'path':<28} {'median µs':>10} {'p99 µs':>10} {'× default':>10}"]
    for r in rows:
        lines.append(
            f"{r.obstacles:>9}  {r.path:<28} {r.timing.median_us:>10.1f} "
            f"{r.timing.p99_us:>10.1f} {r.ratio_to_default:>10.2f}"
        )
    return "\n".join(lines)


def format_throughput(rows: list[dict[str, Any]]) -> str:
    """The throughput table."""
    lines = [
        f"{'engine':<8} {'trials':>6} {'wall s':>8} {'trials/s':>9} {'steps/s':>11} "
        f"{'1000 trials s':>14}  outcomes"
    ]
    for r in rows:
        lines.append(
            f"{r['engine']:<8} {r['trials']:>6} {r['wall_s']:>8.2f} {r['trials_per_s']:>9.2f} "
            f"{r['control_steps_per_s']:>11.0f} {r['projected_1000_trials_s']:>14.1f}  "
            f"{r['outcomes']}"
        )
    return "\n".join(lines)


def cmd_bench(args: argparse.Namespace) -> int:
    from quadcbf.bench.suite import BenchResult, latency, machine_info, throughput

    if args.profile:
        from quadcbf.bench.profile import format_profile, profile

        print("Where a default-path step goes (15 moving obstacles, medians):")
        print(format_profile(profile()))
        return 0
    counts = _counts(args.counts) if args.counts else None
    if args.quick:
        counts = counts or (1, 15, 100)
    if args.samples < 5:
        raise QuadcbfError("--samples: at least 5")
    if args.trials < 0:
        raise QuadcbfError("--trials: must be >= 0")
    engines = ["default", "fast"] if args.engine == "both" else [args.engine]
    backends = None if args.backends is None else [b for b in args.backends.split(",") if b]
    result = BenchResult(machine=machine_info())

    def say(msg: str) -> None:
        print(f"  … {msg}", file=sys.stderr, flush=True)

    result.latency = latency(
        counts=counts or (1, 5, 10, 15, 30, 100, 300),
        samples=args.samples,
        backends=backends,
        cvxpy=not args.no_cvxpy,
        progress=say,
    )
    print("Full hierarchical control step (position QP + mapping + attitude QP), moving obstacles:")
    print(format_latency(result.latency))
    if args.trials:
        for engine in engines:
            say(f"throughput, {engine} engine")
            result.throughput.append(throughput(trials=args.trials, engine=engine))
        print("\nCampaign throughput (15 moving obstacles, 10 s, 100 Hz / 1 kHz):")
        print(format_throughput(result.throughput))
    if args.json:
        Path(args.json).write_text(json.dumps(result.as_dict(), indent=2) + "\n")
        print(f"\n  written to {args.json}")
    return 0


def add_commands(sub: Any) -> None:
    """Register ``bench`` on the CLI's subparsers."""
    p = sub.add_parser("bench", help="benchmark the control step and campaign throughput")
    p.add_argument("--counts", help="obstacle counts, e.g. 1,5,10,15,30,100,300 (default)")
    p.add_argument("--samples", type=int, default=200, help="recorded states per count")
    p.add_argument("--backends", help="other QP backends to time (default: all installed)")
    p.add_argument("--no-cvxpy", action="store_true", help="skip the cvxpy baseline")
    p.add_argument("--trials", type=int, default=8, help="throughput trials (0: skip)")
    p.add_argument("--engine", choices=["default", "fast", "both"], default="default")
    p.add_argument("--quick", action="store_true", help="counts 1, 15, 100 only")
    p.add_argument("--json", help="also write the results as JSON here")
    p.add_argument(
        "--profile", action="store_true", help="only time the pieces of one default-path step"
    )
    p.set_defaults(func=cmd_bench)
