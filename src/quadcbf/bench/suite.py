"""The benchmark suite of ``quadcbf bench``.

Latency: a flight with ``N`` moving obstacles is flown once on the default path and its
states and obstacle snapshots are recorded; every path then computes a *full* hierarchical
step (position QP + mapping + attitude QP, the position layer forced to run) on those same
inputs. Throughput: whole trials of the 15-obstacle, 10 s scenario, on all cores.
"""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any

import numpy as np

from quadcbf.bench.harness import Timing, time_calls
from quadcbf.qp import available_backends
from quadcbf.scenarios import Scenario, build, load_scenario, resolve
from quadcbf.settings import Rates
from quadcbf.world.obstacles import ObstacleSnapshot

DEFAULT_COUNTS = (1, 5, 10, 15, 30, 100, 300)
# solvers that qpsolvers reaches only through sparse conversions: milliseconds a solve
SLOW_BACKENDS = ("qpsolvers:osqp", "qpsolvers:scs", "qpsolvers:highs", "qpsolvers:clarabel")

Sample = tuple[float, np.ndarray, ObstacleSnapshot]


def bench_scenario(n: int, duration: float = 10.0, seed: int = 0) -> Scenario:
    """``n`` moving obstacles (sinusoidal sweeps and patrols) on the 10 m arena, smaller the
    more there are so that they fit."""
    r_hi = 0.5 if n <= 15 else (0.3 if n <= 30 else 0.12)
    return load_scenario(
        "dynamic15",
        [
            f"random_obstacles.count={n}",
            f"random_obstacles.radius=[{r_hi / 2}, {r_hi}]",
            "random_obstacles.clearance=0.3",
            f"duration={duration}",
            f"seed={seed}",
            f"name=bench{n}",
        ],
    )


def record(scenario: Scenario, seconds: float, every: int) -> list[Sample]:
    """States and true obstacle snapshots of the default path's flight, every ``every``
    attitude ticks over the first ``seconds`` (or until the flight stops)."""
    sc = resolve(scenario.model_copy(update={"duration": seconds}))
    setup = build(sc)
    result = setup.simulator.run(sc.start_state())
    log = result.log
    out: list[Sample] = []
    for k in range(0, len(log), every):
        t = float(log["t"][k])
        x = np.array([log[c][k] for c in ("y", "vy", "z", "vz", "phi", "omega")])
        out.append((t, x, setup.obstacles.at(t)))
    return out


def full_step_controller(scenario: Scenario, **updates: Any) -> Any:
    """The default controller of ``scenario`` with the position layer run at every step,
    so that each ``step`` is a full hierarchical step; ``updates`` change its settings."""
    ctrl = scenario.controller
    if updates:
        pos = ctrl.position.model_copy(update={k: v for k, v in updates.items() if k != "solver"})
        ctrl = ctrl.model_copy(
            update={"position": pos, "solver": updates.get("solver", ctrl.solver)}
        )
    rate = scenario.rates.attitude
    sc = scenario.model_copy(
        update={"controller": ctrl, "rates": Rates(position=rate, attitude=rate)}
    )
    return build(resolve(sc)).controller


def stepper(ctrl: Any) -> Callable[[Sample], object]:
    """``ctrl.step`` on a recorded sample."""
    return lambda s: ctrl.step(s[0], s[1], s[2])


@dataclass
class LatencyRow:
    """One path at one obstacle count."""

    path: str
    obstacles: int
    timing: Timing
    ratio_to_default: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "path": self.path,
            "obstacles": self.obstacles,
            **self.timing.as_dict(),
            "ratio_to_default": self.ratio_to_default,
        }


@dataclass
class BenchResult:
    """Everything ``quadcbf bench`` measured."""

    latency: list[LatencyRow] = field(default_factory=list)
    throughput: list[dict[str, Any]] = field(default_factory=list)
    machine: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "machine": self.machine,
            "latency": [r.as_dict() for r in self.latency],
            "throughput": self.throughput,
        }


def machine_info() -> dict[str, Any]:
    """Where the numbers were taken."""

    def v(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "absent"

    return {
        "quadcbf": v("quadcbf"),
        "python": platform.python_version(),
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "numpy": np.__version__,
        "daqp": v("daqp"),
        "cvxpy": v("cvxpy"),
        "numba": v("numba"),
    }


def latency(
    counts: tuple[int, ...] = DEFAULT_COUNTS,
    samples: int = 200,
    backends: list[str] | None = None,
    cvxpy: bool = True,
    cvxpy_samples: int = 40,
    progress: Callable[[str], None] | None = None,
) -> list[LatencyRow]:
    """Full-step latency against obstacle count for every path (see module docstring)."""
    if backends is None:
        backends = [b for b in available_backends() if b != "daqp"]
    rows: list[LatencyRow] = []
    for n in counts:
        scenario = bench_scenario(n)
        # 3 s of flight, sampled evenly
        inputs = record(scenario, 3.0, max(3000 // samples, 1))[:samples]
        paths: list[tuple[str, Callable[[Sample], object], int]] = []

        paths.append(("default (daqp, selection)", stepper(full_step_controller(scenario)), 0))
        paths.append(
            ("daqp, no selection", stepper(full_step_controller(scenario, selection=False)), 0)
        )
        for b in backends:
            paths.append((b, stepper(full_step_controller(scenario, solver=b)), 1))
        if cvxpy:
            from quadcbf.bench.cvxpy_baseline import CvxpyHierarchicalController
            from quadcbf.scenarios.build import make_arena, make_reference

            sc = resolve(scenario)
            base = CvxpyHierarchicalController(
                sc.controller, sc.vehicle, make_reference(sc), make_arena(sc), len(sc.obstacles)
            )
            paths.append(("cvxpy baseline (Clarabel)", stepper(base), 2))
        default_median = math.nan
        for name, fn, kind in paths:
            if progress is not None:
                progress(f"{n} obstacles: {name}")
            subset = inputs if kind == 0 else inputs[: (cvxpy_samples if kind == 2 else 60)]
            if kind == 1 and name in SLOW_BACKENDS:
                subset = inputs[:cvxpy_samples]
            timing = time_calls(
                fn, subset, warmup=min(20, len(subset)), repeats=3 if kind == 0 else 1
            )
            if kind == 0 and name.startswith("default"):
                default_median = timing.median_us
            rows.append(LatencyRow(name, n, timing, timing.median_us / default_median))
    return rows


def _one_trial(args: tuple[int, int, str]) -> tuple[str, int]:
    seed, n, engine = args
    scenario = bench_scenario(n, seed=seed)
    if engine == "fast":
        from quadcbf.fast import run_fast

        result = run_fast(scenario)
    else:
        from quadcbf.runner import run

        result = run(scenario)
    return str(result.metrics["outcome"]), len(result.log)


def throughput(
    trials: int = 8, obstacles: int = 15, engine: str = "default", workers: int | None = None
) -> dict[str, Any]:
    """Trials per second and control steps per second over ``trials`` seeded trials of the
    ``obstacles``-obstacle, 10 s scenario on a process pool of ``workers`` (all cores)."""
    workers = workers or os.cpu_count() or 1
    jobs = [(seed, obstacles, engine) for seed in range(trials)]
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(_one_trial, jobs))
    wall = time.perf_counter() - start
    steps = sum(n for _, n in results)
    return {
        "engine": engine,
        "trials": trials,
        "obstacles": obstacles,
        "workers": workers,
        "wall_s": wall,
        "trials_per_s": trials / wall,
        "control_steps_per_s": steps / wall,
        "outcomes": {o: sum(1 for r, _ in results if r == o) for o in {r for r, _ in results}},
        "projected_1000_trials_s": 1000 * wall / trials,
    }
