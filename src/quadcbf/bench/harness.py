"""A small timing harness: warm-up, repetitions over recorded inputs, robust statistics.

Timings are wall-clock ``perf_counter`` per call; the statistics are the median and the
99th percentile over all calls, and ratios between paths are taken from the same run so
that machine load affects both sides alike.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Timing:
    """Per-call statistics of a timed callable, in microseconds."""

    median_us: float
    p99_us: float
    mean_us: float
    calls: int

    def as_dict(self) -> dict[str, float]:
        """JSON-ready form."""
        return {
            "median_us": self.median_us,
            "p99_us": self.p99_us,
            "mean_us": self.mean_us,
            "calls": self.calls,
        }


def time_calls(
    fn: Callable[[Any], object],
    inputs: Sequence[Any],
    warmup: int = 50,
    repeats: int = 3,
    min_calls: int = 0,
) -> Timing:
    """Time ``fn(x)`` for each ``x`` of ``inputs``, ``repeats`` passes after ``warmup``
    untimed calls (at least ``min_calls`` timed calls in all)."""
    if not inputs:
        raise ValueError("no inputs to time")
    for k in range(warmup):
        fn(inputs[k % len(inputs)])
    samples: list[float] = []
    passes = max(repeats, -(-min_calls // len(inputs)))
    clock = time.perf_counter
    for _ in range(passes):
        for x in inputs:
            start = clock()
            fn(x)
            samples.append(clock() - start)
    arr = np.asarray(samples) * 1e6
    return Timing(
        median_us=float(np.median(arr)),
        p99_us=float(np.percentile(arr, 99)),
        mean_us=float(np.mean(arr)),
        calls=int(arr.size),
    )
