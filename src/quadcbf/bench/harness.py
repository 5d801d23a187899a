"""A small timing harness: per-call times, robust statistics, quiet third-party code.

Python-facing timings are wall-clock ``time.perf_counter`` around each call, with the
garbage collector paused; compiled timings come from the cycle counter inside compiled code
(:mod:`quadcbf.bench.compiled_timing`). Both are summarised the same way: median and 90th
percentile over all timed calls. Ratios between paths are taken from the same run, so that
machine load affects both sides alike.
"""

from __future__ import annotations

import contextlib
import gc
import os
import sys
import time
import warnings
from collections.abc import Callable
from collections.abc import Iterator
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

T = TypeVar("T")


@dataclass(frozen=True)
class Timing:
    """Per-call statistics of a timed call, in microseconds."""

    median_us: float
    p90_us: float
    mean_us: float
    calls: int

    def as_dict(self) -> dict[str, float]:
        """JSON-ready form."""
        return {
            "median_us": self.median_us,
            "p90_us": self.p90_us,
            "mean_us": self.mean_us,
            "calls": self.calls,
        }


def summarize(times_us: NDArray[np.float64] | Sequence[float]) -> Timing:
    """The :class:`Timing` of per-call times in µs (NaN statistics for no calls)."""
    arr = np.asarray(times_us, dtype=float)
    if arr.size == 0:
        return Timing(float("nan"), float("nan"), float("nan"), 0)
    return Timing(
        median_us=float(np.median(arr)),
        p90_us=float(np.percentile(arr, 90)),
        mean_us=float(np.mean(arr)),
        calls=int(arr.size),
    )


def time_calls(
    fn: Callable[[T], object],
    inputs: Sequence[T],
    prepare: Callable[[T], object] | None = None,
    after: Callable[[T, object], object] | None = None,
    warmup: int = 1,
    repeats: int = 3,
) -> NDArray[np.float64]:
    """Per-call µs of ``fn(x)`` for each ``x`` of ``inputs``: ``warmup`` untimed passes,
    then ``repeats`` timed ones. ``prepare(x)`` runs before each call and ``after(x,
    result)`` after it, both outside the timed span (the garbage collector is paused)."""
    if not inputs:
        raise ValueError("no inputs to time")
    clock = time.perf_counter
    out = np.empty(repeats * len(inputs))
    enabled = gc.isenabled()
    gc.disable()
    try:
        k = 0
        for r in range(warmup + repeats):
            for x in inputs:
                if prepare is not None:
                    prepare(x)
                start = clock()
                result = fn(x)
                spent = clock() - start
                if after is not None:
                    after(x, result)
                if r >= warmup:
                    out[k] = spent
                    k += 1
    finally:
        if enabled:
            gc.enable()
    return out * 1e6


@contextlib.contextmanager
def silenced() -> Iterator[None]:
    """Run third-party code with its banners and warnings dropped: Python warnings are
    ignored, and the process's stdout and stderr (file descriptors 1 and 2, where solvers
    written in C print) go to the null device for the duration."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        saved: list[int] = []
        null = os.open(os.devnull, os.O_WRONLY)
        try:
            for fd in (1, 2):
                saved.append(os.dup(fd))
                os.dup2(null, fd)
            yield
        finally:
            for fd, copy in zip((1, 2), saved, strict=False):
                os.dup2(copy, fd)
                os.close(copy)
            os.close(null)


def quiet_call(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)`` inside :func:`silenced`."""
    with silenced():
        return fn(*args, **kwargs)
