"""``quadcbf bench``: print the latency, peer and throughput tables, optionally write JSON.

Every option is read as text and checked here, so that bad input ends as one line,
``quadcbf: error: <option>: <problem>``, and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from quadcbf.errors import QuadcbfError

BENCH_ENGINES = ("compiled", "python", "both")


def _counts(text: str) -> tuple[int, ...]:
    # the largest count is the random fields' cap (issue 13); imported here, not when the
    # command line builds its parser (the schema imports numba)
    from quadcbf.scenarios.schema import MAX_RANDOM_OBSTACLES as MAX_COUNT

    try:
        counts = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise QuadcbfError(
            f"--counts: '{text}' is not a comma-separated list of integers"
        ) from None
    if not counts or any(c < 1 or c > MAX_COUNT for c in counts):
        raise QuadcbfError(f"--counts: each obstacle count must be between 1 and {MAX_COUNT}")
    return counts


def _integer(option: str, text: str, low: int, high: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise QuadcbfError(f"{option}: '{text}' is not an integer") from None
    if not low <= value <= high:
        raise QuadcbfError(f"{option}: must be between {low} and {high}, got {value}")
    return value


def _backends(text: str | None) -> list[str] | None:
    if text is None:
        return None
    from quadcbf.qp import COMPILED
    from quadcbf.qp import available_backends

    names = [b.strip() for b in text.split(",") if b.strip()]
    if names == ["none"]:
        return []
    known = available_backends()
    for b in names:
        if b not in known:
            raise QuadcbfError(
                f"--backends: unknown or uninstalled backend '{b}' "
                f"(installed: {', '.join(known)}; or 'none')"
            )
    return [b for b in names if b != COMPILED]


def _us(value: float) -> str:
    if not math.isfinite(value):
        return "—"
    return f"{value:.1f}" if value < 1000 else f"{value:.0f}"


def _ratio(value: float | None) -> str:
    if value is None or not math.isfinite(value):
        return "—"
    return f"{value:.1f}×" if value < 100 else f"{value:.0f}×"


def _median_p90(timing: Any) -> str:
    return f"{_us(timing.median_us)} / {_us(timing.p90_us)}"


def format_latency(result: Any) -> str:
    """The latency table: per obstacle count and kind of call, the python-facing and the
    compiled medians / p90, the cvxpy baseline's median and the ratios."""
    from quadcbf.bench.suite import COMPILED_PATH
    from quadcbf.bench.suite import CVXPY
    from quadcbf.bench.suite import KIND_NAMES
    from quadcbf.bench.suite import PYTHON

    ratios = {(r["obstacles"], r["call"]): r for r in result.ratios()}
    head = (
        f"{'N':>4}  {'call':<15} {'python µs':>14} {'compiled µs':>14} {'cvxpy µs':>9} "
        f"{'cvxpy/py':>9} {'cvxpy/comp':>10} {'py/comp':>8} {'peers/py':>9}"
    )
    lines = [head]
    for n in sorted({r.obstacles for r in result.latency}):
        for call in KIND_NAMES:
            py = result.find(call, PYTHON, n)
            if py is None:
                continue
            co = result.find(call, COMPILED_PATH, n)
            cv = result.find(call, CVXPY, n)
            ratio = ratios.get((n, call), {})
            peer = [v for k, v in ratio.items() if k.startswith("cbfpy_")]
            peer_text = "/".join(_ratio(v) for v in peer) if peer else "—"
            co_text = _median_p90(co.timing) if co else "—"
            lines.append(
                f"{n:>4}  {call:<15} {_median_p90(py.timing):>14} "
                f"{co_text:>14} {_us(cv.timing.median_us) if cv else '—':>9} "
                f"{_ratio(ratio.get('cvxpy_over_python')):>9} "
                f"{_ratio(ratio.get('cvxpy_over_compiled')):>10} "
                f"{_ratio(ratio.get('python_over_compiled')):>8} {peer_text:>9}"
            )
    return "\n".join(lines)


def format_backends(result: Any) -> str:
    """Other QP backends' python-facing full steps, beside ours."""
    from quadcbf.bench.suite import PYTHON

    rows = [r for r in result.latency if r.path.startswith(PYTHON + " [")]
    if not rows:
        return ""
    lines = [f"{'N':>4}  {'backend':<22} {'median µs':>10} {'p90 µs':>9} {'× ours':>7}"]
    for r in rows:
        ours = result.find(r.call, PYTHON, r.obstacles)
        rel = r.timing.median_us / ours.timing.median_us if ours else math.nan
        name = r.path[len(PYTHON) + 2 : -1]
        lines.append(
            f"{r.obstacles:>4}  {name:<22} {_us(r.timing.median_us):>10} "
            f"{_us(r.timing.p90_us):>9} {_ratio(rel):>7}"
        )
    return "\n".join(lines)


def format_agreement(rows: list[dict[str, Any]]) -> str:
    """The cvxpy baseline's answers against ours."""
    lines = [f"{'N':>4} {'samples':>8} {'failed':>7} {'max |Δa|':>10} {'max |Δu1|':>10} "
             f"{'max |Δu2|':>10}"]
    for r in rows:
        lines.append(
            f"{r['obstacles']:>4} {r['samples']:>8} {r['failed']:>7} "
            f"{r['max_abs_diff_a']:>10.1e} {r['max_abs_diff_u1']:>10.1e} "
            f"{r['max_abs_diff_u2']:>10.1e}"
        )
    return "\n".join(lines)


def format_throughput(rows: list[dict[str, Any]]) -> str:
    """The throughput table."""
    lines = [
        f"{'engine':<9} {'trials':>6} {'wall s':>8} {'trials/s':>9} {'steps/s':>11} "
        f"{'1000 trials s':>14}  outcomes"
    ]
    for r in rows:
        lines.append(
            f"{r['engine']:<9} {r['trials']:>6} {r['wall_s']:>8.2f} {r['trials_per_s']:>9.2f} "
            f"{r['control_steps_per_s']:>11.0f} {r['projected_1000_trials_s']:>14.1f}  "
            f"{r['outcomes']}"
        )
    return "\n".join(lines)


def format_flight_loop(rows: list[dict[str, Any]]) -> str:
    """The compiled flight loop's cost per tick."""
    lines = []
    for r in rows:
        lines.append(
            f"  {r['obstacles']} obstacles, {r['flights']} flights ({r['ticks']} ticks): "
            f"controller step median {r['step_time_median_us']:.2f} µs "
            f"(p90 {r['step_time_p90_us']:.2f}), whole tick {r['wall_per_tick_us']:.2f} µs"
        )
    return "\n".join(lines)


def cmd_bench(args: argparse.Namespace) -> int:
    """Run the benchmark (module docstring)."""
    from quadcbf.bench.suite import DEFAULT_COUNTS
    from quadcbf.bench.suite import BenchResult
    from quadcbf.bench.suite import flight_loop
    from quadcbf.bench.suite import latency
    from quadcbf.bench.suite import machine_info
    from quadcbf.bench.suite import throughput

    samples = _integer("--samples", args.samples, 5, 100000)
    cvxpy_samples = _integer("--cvxpy-samples", args.cvxpy_samples, 1, 100000)
    peer_samples = _integer("--peer-samples", args.peer_samples, 1, 100000)
    trials = _integer("--trials", args.trials, 0, 100000)
    repeats = _integer("--repeats", args.repeats, 1, 1000)
    engine = args.engine
    if engine not in BENCH_ENGINES:
        raise QuadcbfError(
            f"--engine: unknown engine '{engine}' (use one of {', '.join(BENCH_ENGINES)})"
        )
    counts = _counts(args.counts) if args.counts else None
    backends = _backends(args.backends)
    if args.quick:
        counts = counts or (1, 15, 100)
    if args.json:
        out = Path(args.json)
        if out.parent and not out.parent.exists():
            raise QuadcbfError(f"--json: folder '{out.parent}' does not exist")
    if args.scaling:
        from quadcbf.bench.scale import SCALING_COUNTS
        from quadcbf.bench.scale import format_scaling
        from quadcbf.bench.scale import growth_exponent
        from quadcbf.bench.scale import point_cloud
        from quadcbf.bench.scale import scaling

        rows = scaling(counts or SCALING_COUNTS)
        cloud = point_cloud()
        print("Full controller step against the obstacle count (compiled, median µs; discs "
              "at 0.25 per m² around the vehicle; as flown with the near set, and with it off; "
              "ratio = off / near):")
        print(format_scaling(rows, cloud))
        if args.json:
            data = {
                "scaling": [vars(r) for r in rows],
                "exponent_moving": growth_exponent(rows, True),
                "exponent_static": growth_exponent(rows, False),
                "point_cloud": vars(cloud),
            }
            Path(args.json).write_text(json.dumps(data, indent=2) + "\n")
            print(f"\n  written to {args.json}")
        return 0
    if args.profile:
        from quadcbf.bench.profile import format_profile
        from quadcbf.bench.profile import profile

        print("Where a control step goes (15 moving obstacles, medians):")
        print(format_profile(profile()))
        return 0

    def say(msg: str) -> None:
        print(f"  … {msg}", file=sys.stderr, flush=True)

    result = BenchResult(machine=machine_info())
    latency(
        counts=counts or DEFAULT_COUNTS,
        samples=samples,
        backends=backends,
        cvxpy=not args.no_cvxpy,
        cvxpy_samples=cvxpy_samples,
        repeats=repeats,
        progress=say,
        result=result,
        peers=not args.no_peers,
        peer_samples=peer_samples,
    )
    print(
        "Control-step latency on recorded states of the bench flight (N moving obstacles); "
        "medians / p90 in µs.\n"
        "  position layer: rows + position QP + mapping; attitude layer: rows + mapping + "
        "attitude QP;\n"
        "  full step: both, every call; 10 ms period: 1 full step + 9 attitude-only steps.\n"
        "  python: HierarchicalController.step from Python; compiled: the same calls inside "
        "compiled code;\n"
        "  peers/py: cbfpy safety_filter on the same states over our python-facing position "
        "layer."
    )
    print(format_latency(result))
    text = format_backends(result)
    if text:
        print("\nOther QP backends, python-facing full step:")
        print(text)
    if result.agreement:
        print("\ncvxpy baseline's answers against ours with its relaxation, "
              "relaxation: uniform (same samples):")
        print(format_agreement(result.agreement))
    if result.peers:
        from quadcbf.bench.peers import format_rows

        print("\nPeers: cbfpy safety_filter on the same states and barrier rows (µs):")
        print(format_rows(result.peers))
    if trials:
        engines = ["compiled", "python"] if engine == "both" else [engine]
        for e in engines:
            say(f"throughput, {e} engine")
            result.throughput.append(throughput(trials=trials, engine=e))
        print("\nCampaign throughput (15 moving obstacles, 10 s, 100 Hz / 1 kHz, all cores):")
        print(format_throughput(result.throughput))
        say("compiled flight loop")
        result.flight_loop.append(flight_loop())
        print("\nCompiled flight loop, cost per tick (1 kHz, 15 moving obstacles):")
        print(format_flight_loop(result.flight_loop))
    for note in result.notes:
        print(f"\nnote: {note}")
    if args.json:
        Path(args.json).write_text(json.dumps(result.as_dict(), indent=2) + "\n")
        print(f"\n  written to {args.json}")
    return 0


def add_commands(sub: Any) -> None:
    """Register ``bench`` on the CLI's subparsers."""
    p = sub.add_parser("bench", help="benchmark the control step and campaign throughput")
    p.add_argument("--counts", help="obstacle counts, e.g. 1,5,10,15,30,100,300 (default)")
    p.add_argument("--samples", default="200", help="recorded position periods per count")
    p.add_argument("--repeats", default="3", help="timed passes over the samples (ours)")
    p.add_argument(
        "--backends",
        help="other QP backends to time, comma-separated, or 'none' (default: all installed)",
    )
    p.add_argument("--no-cvxpy", action="store_true", help="skip the cvxpy baseline")
    p.add_argument("--cvxpy-samples", default="30", help="samples the cvxpy baseline times")
    p.add_argument("--no-peers", action="store_true", help="skip cbfpy even if installed")
    p.add_argument("--peer-samples", default="50", help="samples cbfpy times")
    p.add_argument("--trials", default="8", help="throughput trials (0: skip throughput)")
    p.add_argument(
        "--engine",
        default="compiled",
        help="engine of the throughput trials: compiled (default), python or both",
    )
    p.add_argument("--quick", action="store_true", help="counts 1, 15, 100 only")
    p.add_argument("--json", help="also write the results as JSON here")
    p.add_argument(
        "--profile", action="store_true", help="only time the pieces of one control step"
    )
    p.add_argument(
        "--scaling",
        action="store_true",
        help="only the scaling curve: the full step among 15 … 100000 moving and static "
        "obstacles (or --counts), its fitted growth exponent, and a point-cloud row",
    )
    p.set_defaults(func=cmd_bench)
