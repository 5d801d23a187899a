"""The measurements of docs/sensing.md (issue 9): seeded trials per sensing/plant condition,
with Wilson 95 % intervals. Usage: python scripts/sensing_trials.py [TRIALS] [OUT.json]"""

from __future__ import annotations

import json
import math
import sys
import time
from typing import Any

from quadcbf.experiments.stats import wilson
from quadcbf.scenarios.loader import load_scenario
from quadcbf.scenarios.schema import PlantSpec, SensingSpec
from quadcbf.sensed import run_sensed

NOISE: dict[str, Any] = {"position_noise_m": 0.01, "velocity_noise_mps": 0.02}
CONDITIONS: dict[str, tuple[dict[str, Any] | None, dict[str, Any] | None]] = {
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
    "mass +20%, 30 ms motor lag": ({}, {"mass_error": 0.2, "motor_time_constant_s": 0.03}),
    "mass -20%, 30 ms motor lag": ({}, {"mass_error": -0.2, "motor_time_constant_s": 0.03}),
    "noise+20ms, mass +20%, 30 ms lag": (
        {**NOISE, "latency_s": 0.02}, {"mass_error": 0.2, "motor_time_constant_s": 0.03}),
    "obstacle velocity tracked (cv, 5 cm, 30 Hz, 10% dropout)": (
        {"obstacle_position_noise_m": 0.05, "obstacle_rate_hz": 30.0, "dropout": 0.1,
         "tracker": "cv"}, None),
}
SCENARIOS = ("crossing", "dynamic15")


def main() -> None:
    trials = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    out = sys.argv[2] if len(sys.argv) > 2 else "sensing_trials.json"
    results: dict[str, Any] = {}
    for scenario_name in SCENARIOS:
        base = load_scenario(scenario_name)
        tilt = base.controller.attitude.max_tilt
        for label, (sensing, plant) in CONDITIONS.items():
            rows = []
            started = time.perf_counter()
            for seed in range(trials):
                s = base.model_copy(update={
                    "seed": seed,
                    "sensing": SensingSpec(**sensing) if sensing is not None else None,
                    "plant": PlantSpec(**plant) if plant is not None else None,
                })
                m = run_sensed(s).metrics
                rows.append(m)
            n = len(rows)
            coll = sum(r["outcome"] == "collision" for r in rows)
            goal = sum(r["goal_reached"] for r in rows)
            flips = sum(r["max_abs_roll"] > tilt + 0.05 for r in rows)
            clear = [r.get("min_clearance_m", math.nan) for r in rows]
            key = f"{scenario_name} | {label}"
            results[key] = {
                "n": n, "collision": wilson(coll, n).pct(), "goal": wilson(goal, n).pct(),
                "roll_above_tilt_limit": wilson(flips, n).pct(),
                "max_abs_roll": max(r["max_abs_roll"] for r in rows),
                "min_clearance_m": min(clear), "estimation_rms_m": max(
                    r["estimation_rms_m"] for r in rows),
                "seconds": round(time.perf_counter() - started, 1),
            }
            print(key, results[key], flush=True)
    with open(out, "w") as f:
        json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
