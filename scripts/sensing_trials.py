"""The measurements of docs/sensing.md (issue 9): seeded trials per sensing/plant condition,
with Wilson 95 % intervals, measured on the true geometry.

Usage: python scripts/sensing_trials.py TRIALS OUT.json [--set latency|issue9|all]
       [--scenarios crossing,dynamic15] [--first-seed 0] [--seeds 3,17,...]
       [--override KEY=VALUE ...]

``--set latency``: the latency conditions of the first measurement; ``issue9``: perfect
sensing, the issue's combined setting with and without the robust margin and the bias
estimate, 50 ms total latency, and mass error / motor lag / tracker alone.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Sequence
from typing import Any

from quadcbf.experiments.stats import wilson
from quadcbf.runner import run
from quadcbf.scenarios.loader import load_scenario
from quadcbf.scenarios.schema import PlantSpec, SensingSpec
from quadcbf.sensed import run_sensed

Condition = tuple[dict[str, Any] | None, dict[str, Any] | None]

NOISE: dict[str, Any] = {"position_noise_m": 0.01, "velocity_noise_mps": 0.02}
LATENCY: dict[str, Condition] = {
    "perfect": ({}, None),
    "noise+10ms": ({**NOISE, "latency_s": 0.01}, None),
    "noise+20ms": ({**NOISE, "latency_s": 0.02}, None),
    "noise+30ms, no compensation": (
        {**NOISE, "latency_s": 0.03, "compensate_latency": False}, None),
    "noise+30ms, compensated": ({**NOISE, "latency_s": 0.03}, None),
    "noise+50ms, no compensation": (
        {**NOISE, "latency_s": 0.05, "compensate_latency": False}, None),
    "noise+50ms, compensated": ({**NOISE, "latency_s": 0.05}, None),
    "noise+30+20ms (sense+act), compensated": (
        {**NOISE, "latency_s": 0.03, "actuation_latency_s": 0.02}, None),
}
# the issue's combined setting: 2 cm, 5 cm/s, 5 cm detections at 30 Hz, 20 ms sensing and
# 10 ms actuation latency; a 30 ms motor time constant and +20 % mass
COMBINED_SENSING: dict[str, Any] = {
    "position_noise_m": 0.02, "velocity_noise_mps": 0.05, "obstacle_position_noise_m": 0.05,
    "obstacle_rate_hz": 30.0, "latency_s": 0.02, "actuation_latency_s": 0.01}
COMBINED_PLANT: dict[str, Any] = {"motor_time_constant_s": 0.03, "mass_error": 0.2}
BIAS: dict[str, Any] = {"estimate_disturbance": True}
ROBUST: dict[str, Any] = {"robust_margin_sigma": 2.0, "robust_margin_horizon_s": 0.1}
#: the controller's rotor model: the combined setting's 30 ms motor lag, identified
ROTOR_MODEL: dict[str, Any] = {"model_motor_time_constant_s": 0.03}
TRACKER: dict[str, Any] = {"obstacle_position_noise_m": 0.05, "obstacle_rate_hz": 30.0,
                           "dropout": 0.1, "tracker": "cv"}
ISSUE9: dict[str, Condition] = {
    "perfect": ({}, None),
    "combined": (COMBINED_SENSING, COMBINED_PLANT),
    "combined + bias": ({**COMBINED_SENSING, **BIAS}, COMBINED_PLANT),
    "combined + bias + margin 2σ (τ 0.1 s)": (
        {**COMBINED_SENSING, **BIAS, **ROBUST}, COMBINED_PLANT),
    "combined + bias + margin 2σ + rotor model": (
        {**COMBINED_SENSING, **BIAS, **ROBUST, **ROTOR_MODEL}, COMBINED_PLANT),
    "combined + bias + rotor model": ({**COMBINED_SENSING, **BIAS, **ROTOR_MODEL}, COMBINED_PLANT),
    "50 ms total latency (40 + 10), noise": (
        {**NOISE, "latency_s": 0.04, "actuation_latency_s": 0.01}, None),
    "mass +20%": ({}, {"mass_error": 0.2}),
    "mass +20% + bias": (BIAS, {"mass_error": 0.2}),
    "mass -20%": ({}, {"mass_error": -0.2}),
    "mass -20% + bias": (BIAS, {"mass_error": -0.2}),
    "motor lag 30 ms": ({}, {"motor_time_constant_s": 0.03}),
    "tracker (cv, 5 cm, 30 Hz, 10% dropout)": (TRACKER, None),
}
SETS = {"latency": LATENCY, "issue9": ISSUE9, "all": {**LATENCY, **ISSUE9}}


def trial_rows(scenario_name: str, sensing: dict[str, Any] | None,
               plant: dict[str, Any] | None, seeds: Sequence[int],
               overrides: list[str] | None = None) -> list[dict[str, Any]]:
    """The metrics of one sensed flight per seed (``overrides``: ``KEY=VALUE`` settings
    applied to the scenario first, as ``quadcbf run --set``)."""
    # the reactive controller, as at perfect sensing (a sensed flight has no planner)
    base = load_scenario(scenario_name, ["planner.kind=none", *(overrides or [])])
    rows = []
    perfect = not sensing and not plant
    for seed in seeds:
        s = base.model_copy(update={
            "seed": seed,
            "sensing": SensingSpec(**sensing) if sensing is not None else None,
            "plant": PlantSpec(**plant) if plant is not None else None,
        })
        if perfect:
            # the plain flight (an empty block flies it bit for bit), on the compiled engine
            flown = run(base.model_copy(update={"seed": seed}), engine="compiled")
            rows.append({**flown.metrics, "estimation_rms_m": 0.0})
        else:
            rows.append(run_sensed(s).metrics)
    return rows


def summary(rows: list[dict[str, Any]], tilt: float) -> dict[str, Any]:
    """Counts with Wilson 95 % intervals; ``wall_hits``: collisions with a side of the arena
    (ground included), not an obstacle."""
    n = len(rows)
    coll = [r for r in rows if r["outcome"] == "collision"]
    walls = sum(not str(r.get("collided_with") or "").startswith("obstacle") for r in coll)
    clear = [r.get("min_clearance_m", math.nan) for r in rows]
    return {
        "n": n, "collision": wilson(len(coll), n).pct(), "collisions": len(coll),
        "wall_hits": walls, "goal": wilson(sum(r["goal_reached"] for r in rows), n).pct(),
        "goals": sum(r["goal_reached"] for r in rows),
        "roll_above_tilt_limit": sum(r["max_abs_roll"] > tilt for r in rows),
        "max_abs_roll": max(r["max_abs_roll"] for r in rows),
        "min_clearance_m": min(clear),
        "median_min_clearance_m": sorted(clear)[n // 2],
        "estimation_rms_m": max(r["estimation_rms_m"] for r in rows),
        "outcomes": sorted({str(r["outcome"]) for r in rows}),
        "trials": [[str(r["outcome"]), r.get("collided_with"), r.get("min_clearance_m"),
                    r["max_abs_roll"]] for r in rows],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trials", type=int)
    parser.add_argument("out")
    parser.add_argument("--set", choices=sorted(SETS), default="issue9")
    parser.add_argument("--scenarios", default="crossing,dynamic15")
    parser.add_argument("--only", default="", help="condition labels separated by semicolons")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--seeds", default="",
                        help="comma-separated seeds to fly instead of TRIALS from --first-seed")
    parser.add_argument("--override", action="append", default=[], metavar="KEY=VALUE",
                        help="a scenario setting applied before each condition (repeatable)")
    args = parser.parse_args()
    conditions = SETS[args.set]
    if args.only:
        wanted = args.only.split(";")
        unknown = [w for w in wanted if w not in conditions]
        if unknown:
            parser.error(f"--only: unknown condition {unknown[0]!r}")
        conditions = {k: v for k, v in conditions.items() if k in wanted}
    seeds: Sequence[int] = range(args.first_seed, args.first_seed + args.trials)
    if args.seeds:
        seeds = [int(seed) for seed in args.seeds.split(",")]
    results: dict[str, Any] = {}
    for scenario_name in args.scenarios.split(","):
        tilt = load_scenario(scenario_name, args.override).controller.attitude.max_tilt
        for label, (sensing, plant) in conditions.items():
            started = time.perf_counter()
            rows = trial_rows(scenario_name, sensing, plant, seeds, args.override)
            key = f"{scenario_name} | {label}"
            span = [seeds[0], seeds[-1]] if isinstance(seeds, range) else list(seeds)
            results[key] = {**summary(rows, tilt), "seeds": span,
                            "overrides": args.override,
                            "seconds": round(time.perf_counter() - started, 1)}
            print(key, results[key], flush=True)
            with open(args.out, "w") as f:
                json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
