"""A cycle counter for compiled code (``llvm.readcyclecounter``, RDTSC on x86-64).

Only used where :data:`AVAILABLE` (x86-64): on other CPUs the instruction may trap in user
space, so the flight leaves its timing columns NaN there. Cycles are turned into seconds
with :func:`seconds_per_cycle`, measured once per process.
"""

from __future__ import annotations

import math
import platform
import time
from functools import lru_cache

from llvmlite import ir
from numba import njit
from numba import types
from numba.extending import intrinsic

AVAILABLE = platform.machine().lower() in ("x86_64", "amd64")


@intrinsic
def cycles(typingctx):  # type: ignore[no-untyped-def]
    """The CPU's cycle counter as an int64 (call only where :data:`AVAILABLE`)."""
    sig = types.int64()

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        fnty = ir.FunctionType(ir.IntType(64), [])
        fn = builder.module.declare_intrinsic("llvm.readcyclecounter", fnty=fnty)
        return builder.call(fn, [])

    return sig, codegen


@njit(cache=True, error_model="numpy")
def cycle_count():  # type: ignore[no-untyped-def]
    """The cycle counter, callable from Python."""
    return cycles()


@lru_cache(maxsize=1)
def seconds_per_cycle() -> float:
    """The cycle counter's period, measured once per process against ``time.perf_counter``
    over about 20 ms (NaN where the counter is not :data:`AVAILABLE`)."""
    if not AVAILABLE:
        return math.nan
    cycle_count()
    c0 = cycle_count()
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < 0.02:
        pass
    c1 = cycle_count()
    t1 = time.perf_counter()
    return (t1 - t0) / (c1 - c0) if c1 > c0 else math.nan
