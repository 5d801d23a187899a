"""The ``quadcbf`` command line: run, scenarios, plot, animate.

Bad input ends with one line on stderr naming the field and the problem, and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from typing import NoReturn

from quadcbf.errors import QuadcbfError

EXIT_BAD_INPUT = 2


def _summary(name: str, m: dict[str, Any]) -> str:
    def f(x: Any, fmt: str) -> str:
        return "-" if x is None else format(x, fmt)

    rows = [
        ("scenario", name),
        ("outcome", m["outcome"] + (f" ({m['collided_with']})" if m.get("collided_with") else "")),
        ("time to goal [s]", f(m["time_to_goal"], ".2f")),
        ("final error [m] / [%]", f"{m['final_error_m']:.3f} / {m['final_error_pct']:.2f}"),
        (
            "min clearance [m]",
            f(m["min_clearance_m"], ".3f")
            + (
                f" (obstacle {m['min_clearance_obstacle']} at t={m['min_clearance_time']:.2f} s)"
                if m["min_clearance_obstacle"] is not None
                else ""
            ),
        ),
        ("min clearance, walls too [m]", f(m.get("min_clearance_all_m"), ".3f")),
        ("collision", str(m["collision"])),
        ("QP failures pos / att", f"{m['position_qp_failures']} / {m['attitude_qp_failures']}"),
        (
            "fallbacks relaxed / emergency",
            f"{m['position_relaxed'] + m['attitude_relaxed']} / "
            f"{m['position_emergency'] + m['attitude_emergency']}",
        ),
        (
            "barrier slack steps pos / att",
            f"{m['position_barrier_relaxed_steps']} / {m['attitude_barrier_relaxed_steps']}",
        ),
        ("roll-rate RMS [rad/s]", f"{m['roll_rate_rms']:.3f}"),
        ("control period p50 [us]", f(m["control_period_time_p50_us"], ".0f")),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def _progress(total: float, label: str) -> tuple[Callable[[float], None], Callable[[], None]]:
    from tqdm import tqdm

    bar = tqdm(
        total=round(total, 2),
        unit="s",
        desc=label,
        leave=False,
        file=sys.stderr,
        disable=None,
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s sim [{elapsed}<{remaining}]",
    )

    def update(t: float) -> None:
        bar.update(round(t - bar.n, 2))

    return update, bar.close


def _default_out(name: str) -> Path:
    from quadcbf.results.run_dir import safe_folder_name

    name = safe_folder_name(name)  # a scenario's name never picks a path outside runs/
    base = Path("runs") / name
    if not base.exists():
        return base
    k = 2
    while (Path("runs") / f"{name}-{k}").exists():
        k += 1
    return Path("runs") / f"{name}-{k}"


def cmd_run(args: argparse.Namespace) -> int:
    from quadcbf.runner import run
    from quadcbf.scenarios import load_scenario

    scenario = load_scenario(args.scenario, args.set)
    from quadcbf.results.run_dir import check_out

    out = Path(args.out) if args.out else _default_out(scenario.name)
    check_out(out, args.force)  # before the flight: refuse a folder it must not replace
    update, close = _progress(scenario.duration, scenario.name)
    try:
        result = run(scenario, progress=update, engine=args.engine)
    finally:
        close()
    result.write(out, force=args.force, record=command_record(args))
    print(_summary(scenario.name, result.metrics))
    print(f"  written to {out}")
    if args.plot:
        _plot(out)
    return 0


def command_record(args: argparse.Namespace) -> dict[str, Any]:
    """What ``run.json`` keeps of the command that made a run: its ``argv`` (program name
    first) and its ``--set`` overrides, as given."""
    return {
        "argv": ["quadcbf", *getattr(args, "argv", [])],
        "overrides": list(getattr(args, "set", None) or []),
    }


def cmd_avoidability(args: argparse.Namespace) -> int:
    from quadcbf.results.avoidability import assess_run

    verdict = assess_run(Path(args.run_dir))
    if verdict is None:
        print(f"{args.run_dir}: no collision")
        return 0
    if args.json:
        print(json.dumps(verdict.metrics()))
        return 0
    print(f"collision at t = {verdict.t_hit:.3f} s; {verdict.family_size} manoeuvres per start")
    for r in verdict.leads:
        word = "escape" if r.escaped else "no escape found"
        print(f"  from t = {r.t0:7.3f} s ({r.lead_s:5.3f} s before): best clearance "
              f"{r.margin_m:+.3f} m  {word}  plan {r.plan}")
    if verdict.avoidable:
        print(f"avoidable (the controller's fault): an escape from {verdict.escape_lead_s:.3f} s "
              f"before the hit, best clearance {verdict.escape_margin_m:+.3f} m")
    elif verdict.unavoidable_from_s is not None:
        print(f"no escape found in the family from t = {verdict.unavoidable_from_s:.3f} s on")
    else:
        print("no start time to search from")
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    from quadcbf.scenarios import builtin_names
    from quadcbf.scenarios import load_scenario

    names = builtin_names()
    width = max(len(n) for n in names)
    for n in names:
        print(f"{n:<{width}}  {load_scenario(n).description}")
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    import json

    from quadcbf.scenarios import Scenario

    print(json.dumps(Scenario.model_json_schema(), indent=2))
    return 0


def _scene(data: dict[str, Any], metrics: dict[str, Any] | None = None) -> Any:
    """The figures' view of a resolved scenario (figures read no scenario themselves), with
    the run's outcome from its ``metrics`` when given."""
    import math

    import numpy as np

    from quadcbf.figures import Scene
    from quadcbf.scenarios.builder import make_reference
    from quadcbf.scenarios.loader import validate

    scenario = validate(data)
    a = scenario.arena
    r_v = scenario.vehicle.collision_radius
    position = scenario.controller.position
    margin = position.safety_margin
    path = times = None
    if scenario.reference.kind == "line":
        ref = make_reference(scenario)
        times = np.linspace(0.0, scenario.duration, 400)
        path = np.array([ref.state(t)[0] for t in times])
    metrics = metrics or {}
    if metrics.get("planner_path"):  # the planner's last plan (issue 10)
        path, times = np.asarray(metrics["planner_path"], dtype=float), None
    replans = tuple(  # every plan the planner made, with when it made it
        (float(p["t"]), np.asarray(p["path"], dtype=float))
        for p in metrics.get("planner_plans") or () if len(p.get("path") or ()) >= 2
    )
    attitude = scenario.controller.attitude
    f_max = scenario.vehicle.max_rotor_force
    return Scene(
        arena=(a.y_min, a.y_max, a.z_min, a.z_max),
        start=scenario.start,
        goal=scenario.goal,
        obstacle_radii=tuple(o.bounding_radius for o in scenario.obstacles),
        safety_radii=tuple(o.bounding_radius + r_v + margin for o in scenario.obstacles),
        obstacle_shapes=tuple(o.geometry() for o in scenario.obstacles),
        vehicle_radius=r_v,
        reference_path=path,
        reference_times=times,
        replans=replans,
        title=f"{scenario.name}: {scenario.description}" if scenario.description else scenario.name,
        obstacle_names=tuple(o.name or f"obs {j}" for j, o in enumerate(scenario.obstacles)),
        cbf_alpha=position.cbf.alpha,
        cbf_beta=position.cbf.beta,
        barrier=position.obstacle_barrier,
        max_thrust=2.0 * f_max if math.isfinite(f_max) else None,
        max_tilt=attitude.max_tilt if attitude.tilt_barrier else None,
        position_max_tilt=position.max_tilt,
        outcome=str(metrics.get("outcome") or ""),
        collided_with=str(metrics.get("collided_with") or ""),
    )


def _plot(run_dir: Path, out: Path | None = None) -> list[Path]:
    from quadcbf.figures import save_all
    from quadcbf.results.run_dir import read_run

    log, metrics, scenario = read_run(run_dir)
    scene = _scene(scenario, metrics)
    if len(log) and scene.n_obstacles and log["obs_y"].shape[1] == 0:
        raise QuadcbfError(
            f"plot: {run_dir}: the step log keeps no per-obstacle columns ({scene.n_obstacles} "
            "obstacles is above the log's cap, see docs/performance.md), and the figures "
            "draw the obstacles from them")
    paths = save_all(log, scene, out or run_dir)
    for p in paths:
        print(f"  figure {p}")
    return paths


def _run_label(run_dir: Path, scenario: dict[str, Any]) -> str:
    barrier = scenario.get("controller", {}).get("position", {}).get("obstacle_barrier", "")
    names = {
        "time_varying": "TV CBF", "time_invariant": "TI CBF", "collision_cone": "CC CBF",
        "none": "no CBF",
    }
    return f"{run_dir.name} ({names.get(barrier, barrier)})" if barrier else run_dir.name


def _comparison(runs: list[Path], labels: Sequence[str] | None, target: Path) -> Path:
    """Write the figure of two or more runs on one scene to ``target``."""
    from quadcbf.figures import save_comparison
    from quadcbf.results.run_dir import read_run

    if labels and len(labels) != len(runs):
        raise QuadcbfError(f"--labels: give {len(runs)} labels, one a run (got {len(labels)})")
    flown = [read_run(r) for r in runs]
    scenes = [_scene(scenario, metrics) for _, metrics, scenario in flown]
    if len({sc.n_obstacles for sc in scenes}) > 1:
        raise QuadcbfError("the runs have different obstacles; an overlay needs one scene")
    names = list(labels) if labels else [
        _run_label(r, scenario) for r, (_, _, scenario) in zip(runs, flown, strict=True)
    ]
    path = save_comparison(
        [(log, sc, name) for (log, _, _), sc, name in zip(flown, scenes, names, strict=True)],
        target,
    )
    print(f"  figure {path}")
    return path


def cmd_plot(args: argparse.Namespace) -> int:
    runs = [Path(r) for r in args.run_dir]
    out = Path(args.out) if args.out else None
    if len(runs) == 1:
        _plot(runs[0], out)
        return 0
    if len(runs) != 2:
        raise QuadcbfError("plot: give one run folder (its figures) or two (an overlay); "
                           "quadcbf compare overlays more")
    _comparison(runs, args.labels, (out or runs[0]) / f"overlay-{runs[1].name}.png")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from quadcbf.results.run_dir import safe_folder_name

    runs = [Path(r) for r in args.run_dir]
    if len(runs) < 2:
        raise QuadcbfError("compare: give at least two run folders")
    if args.out:
        target = Path(args.out)
        if target.suffix.lower() not in (".png", ".pdf", ".svg"):
            raise QuadcbfError(f"--out: '{target}' must end in .png, .pdf or .svg")
    else:
        target = runs[0] / (safe_folder_name("compare-" + "-".join(r.name for r in runs[1:]))
                            + ".png")
    _comparison(runs, args.labels, target)
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from quadcbf.figures import animate
    from quadcbf.results.run_dir import read_run

    run_dir = Path(args.run_dir)
    if args.fps <= 0:
        raise QuadcbfError("--fps: must be positive")
    if args.speed <= 0:
        raise QuadcbfError("--speed: must be positive")
    if args.dpi <= 0 or args.width <= 0 or args.height <= 0:
        raise QuadcbfError("--dpi, --width, --height: must be positive")
    log, metrics, scenario = read_run(run_dir)
    fmt = args.format
    target = Path(args.out) if args.out else run_dir / f"animation.{fmt or 'gif'}"
    update, close = _frames_progress()
    try:
        path = animate(log, _scene(scenario, metrics), target, fps=args.fps,
                       max_frames=args.max_frames, speed=args.speed, dpi=args.dpi,
                       size=(args.width, args.height), fmt=fmt, progress=update)
    finally:
        close()
    from quadcbf.figures import playback

    play = playback(log["t"], args.fps, args.speed, args.max_frames)  # what animate drew
    n = len(play.frames)
    print(f"  animation {path}: {n} frames at {args.fps:g} fps, {n / args.fps:.2f} s "
          f"({play.speed:.2f}x real time)")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from quadcbf.viewer import write_view

    if args.max_frames < 2:
        raise QuadcbfError("--max-frames: must be at least 2")
    path = write_view(Path(args.run_dir), Path(args.out) if args.out else None, args.max_frames)
    print(f"  viewer {path}")
    return 0


def _frames_progress() -> tuple[Callable[[int, int], None], Callable[[], None]]:
    from tqdm import tqdm

    bar: list[Any] = []

    def update(done: int, total: int) -> None:
        if not bar:
            bar.append(tqdm(total=total, unit="frame", desc="animate", leave=False,
                            file=sys.stderr, disable=None))
        bar[0].update(done - bar[0].n)

    def close() -> None:
        if bar:
            bar[0].close()

    return update, close


def _gain_pair(text: str) -> tuple[float, float]:
    """``"a,b"`` of ``--alpha-beta``: two finite positive numbers."""
    parts = text.split(",")
    try:
        alpha, beta = (float(v) for v in parts)
    except ValueError:
        raise QuadcbfError(
            f"--alpha-beta: expected ALPHA,BETA (two numbers), got '{text}'"
        ) from None
    if not all(math.isfinite(v) and v > 0 for v in (alpha, beta)):
        raise QuadcbfError(
            f"--alpha-beta: alpha and beta must be finite and positive, got '{text}'"
        )
    return alpha, beta


def cmd_feasibility(args: argparse.Namespace) -> int:
    from quadcbf.feasibility import feasibility_grid
    from quadcbf.figures.feasibility import feasibility_figure
    from quadcbf.figures.plots import save_figure

    out = Path(args.out)
    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise QuadcbfError(f"--out: expected a .png, .pdf or .svg file, got '{args.out}'")
    if not all(math.isfinite(v) for v in args.velocity):
        raise QuadcbfError(f"--velocity: expected two finite numbers, got {args.velocity}")
    if not all(math.isfinite(s) and s >= 0 for s in args.speed_scales):
        raise QuadcbfError(f"--speed-scales: expected finite numbers >= 0, got {args.speed_scales}")
    if not 2 <= args.resolution <= 1000:
        raise QuadcbfError(f"--resolution: expected 2..1000 cells, got {args.resolution}")
    if not (math.isfinite(args.time) and args.time >= 0):
        raise QuadcbfError(f"--time: expected a finite time >= 0, got {args.time}")
    gains = [_gain_pair(text) for text in args.alpha_beta]
    velocity = (args.velocity[0], args.velocity[1])
    maps = feasibility_grid(args.scenario, velocity, gains, args.speed_scales, args.resolution,
                            args.time, args.set)
    title = (f"Position QP feasibility ({args.scenario}, t = {args.time:g} s, vehicle velocity "
             f"({velocity[0]:g}, {velocity[1]:g}) m/s): green feasible, red infeasible")
    fig = feasibility_figure(maps, gains, args.speed_scales, title)
    print(f"  figure {save_figure(fig, out)}")
    return 0


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose every error is one line naming the argument, exit code 2
    (argparse's own prints the whole usage first)."""

    def error(self, message: str) -> NoReturn:
        print(f"quadcbf: error: {message}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def _command(
    sub: argparse._SubParsersAction[Any],
    name: str,
    run: Callable[[argparse.Namespace], int],
    about: str,
) -> argparse.ArgumentParser:
    """Register the subcommand ``name`` on ``sub`` (``about``: its help line), run by
    ``run``; returns its parser, for its arguments."""
    p = sub.add_parser(name, help=about)
    p.set_defaults(func=run)
    return p


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``quadcbf`` command."""
    from quadcbf import __version__
    from quadcbf.engine_names import add_engine_argument

    parser = OneLineParser(
        prog="quadcbf", description="Hierarchical CLF-CBF-QP control of a planar quadrotor."
    )
    parser.add_argument("--version", action="version", version=f"quadcbf {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = _command(sub, "run", cmd_run, "fly a scenario (a built-in name or a YAML file)")
    p.add_argument("scenario", help="built-in scenario name or path to a YAML file")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a setting, e.g. controller.position.cbf.alpha=8 (repeatable)",
    )
    p.add_argument("--out", help="run folder to write (default: runs/NAME)")
    p.add_argument("--force", action="store_true", help="overwrite an existing run folder")
    p.add_argument("--plot", action="store_true", help="also write the figures")
    add_engine_argument(p)

    _command(sub, "scenarios", cmd_scenarios, "list the built-in scenarios")

    _command(sub, "schema", cmd_schema, "print the JSON Schema of a scenario file (for editors)")

    p = _command(sub, "plot", cmd_plot,
                 "write the figures of a run folder, or overlay two runs (RUN_A RUN_B)")
    p.add_argument("run_dir", nargs="+", metavar="RUN", help="one run folder, or two to overlay")
    p.add_argument("--out", help="folder to write into (default: the (first) run folder)")
    p.add_argument("--labels", nargs=2, metavar=("A", "B"), help="legend labels of an overlay")

    p = _command(sub, "compare", cmd_compare,
                 "overlay two or more runs on one scene (paths, clearance, goal, roll)")
    p.add_argument("run_dir", nargs="+", metavar="RUN", help="two or more run folders")
    p.add_argument("--labels", nargs="+", metavar="LABEL",
                   help="legend labels, one a run (default: folder name and barrier)")
    p.add_argument("--out", help="figure to write (.png, .pdf or .svg; default: "
                   "RUN_A/compare-B-C....png)")

    p = _command(sub, "animate", cmd_animate,
                 "write an animation (GIF, or MP4 with ffmpeg) of a run")
    p.add_argument("run_dir")
    p.add_argument("--fps", type=float, default=20.0, help="frames per second (default 20)")
    p.add_argument(
        "--speed", type=float, default=1.0,
        help="seconds of flight per second of video (default 1: real time)",
    )
    p.add_argument("--dpi", type=int, default=100, help="pixels per inch (default 100)")
    p.add_argument("--width", type=float, default=8.0, help="width in inches (default 8)")
    p.add_argument("--height", type=float, default=10.0, help="height in inches (default 10)")
    p.add_argument("--max-frames", type=int, default=900,
                   help="most frames; a longer flight plays faster (default 900)")
    p.add_argument("--format", choices=("gif", "mp4"), default=None,
                   help="gif (pillow) or mp4 (needs ffmpeg); default: from --out, else gif")
    p.add_argument("--out", help="file to write (default: RUN/animation.gif or .mp4)")

    p = _command(sub, "avoidability", cmd_avoidability, "was a run's collision avoidable? "
                 "(search escapes against the true obstacle motion)")
    p.add_argument("run_dir", metavar="RUN", help="a run folder")
    p.add_argument("--json", action="store_true", help="print the metric keys as JSON")

    p = _command(sub, "view", cmd_view,
                 "write an interactive HTML viewer of a run (time slider; one offline file)")
    p.add_argument("run_dir")
    p.add_argument("--out", help="file to write (default: RUN/view.html)")
    p.add_argument("--max-frames", type=int, default=4000,
                   help="most log rows in the page; longer logs are thinned (default 4000)")

    p = _command(sub, "feasibility", cmd_feasibility, "map where the position QP's hard rows "
                 "are feasible (panels: gains x obstacle speed)")
    p.add_argument("scenario", help="built-in scenario name or path to a YAML file")
    p.add_argument("--velocity", nargs=2, type=float, default=[0.0, 0.0], metavar=("VY", "VZ"),
                   help="the vehicle's velocity at every cell, m/s (default 0 0)")
    p.add_argument("--alpha-beta", nargs="+", default=["3,4"], metavar="A,B",
                   help="(alpha, beta) of the position barriers, one panel row each (default 3,4)")
    p.add_argument("--speed-scales", nargs="+", type=float, default=[0.0, 1.0, 2.0],
                   metavar="S", help="obstacle speed scales, one panel column each (default 0 1 2)")
    p.add_argument("--resolution", type=int, default=40,
                   help="cells across the arena's width (default 40)")
    p.add_argument("--time", type=float, default=0.0, help="obstacles where they are at t (s)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting, e.g. controller.position.obstacle_barrier="
                        "collision_cone (repeatable)")
    p.add_argument("--out", required=True, help="figure file (.png, .pdf or .svg)")

    from quadcbf.bench.cli import add_commands as add_bench
    from quadcbf.experiments.cli import add_commands as add_experiments

    add_experiments(sub)
    add_bench(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, and turn bad input into one line and exit code 2."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.argv = argv  # recorded in a run folder's run.json
    try:
        code: int = args.func(args)
        return code
    except QuadcbfError as exc:
        print(f"quadcbf: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ValueError as exc:  # settings validated outside the loaders (e.g. bench)
        # pydantic's ValidationError, imported only here: it takes ~25 ms to import, and
        # whatever raised one has imported it already
        from pydantic import ValidationError

        if not isinstance(exc, ValidationError):
            raise
        from quadcbf.scenarios.loader import format_validation_error

        print(f"quadcbf: error: {format_validation_error(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("quadcbf: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `quadcbf scenarios | head`
        sys.stderr.close()
        return 0
    except OSError as exc:  # a read-only folder, a full disk, ...: one line, not a traceback
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"quadcbf: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (MemoryError, RecursionError) as exc:
        what = "out of memory" if isinstance(exc, MemoryError) else "input nested too deep"
        print(f"quadcbf: error: {what} (reduce the size of the input)", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
