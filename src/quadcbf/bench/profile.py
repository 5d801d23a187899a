"""Where the time of one control step goes (``quadcbf bench --profile``).

On the bench's recorded states (15 moving obstacles by default), each kind of call is timed
Python-facing and compiled (the difference is what the call from Python costs: argument
checks, the dispatch into compiled code, the :class:`~quadcbf.controllers.Command`), beside
the barrier rows alone (the kernel called from Python) and the step's own measure of its QP
solves (the cycle counter inside the compiled solver).
"""

from __future__ import annotations

import math

import numpy as np

from quadcbf.bench.harness import summarize
from quadcbf.bench.harness import time_calls
from quadcbf.bench.suite import Period
from quadcbf.bench.suite import bench_scenario
from quadcbf.bench.suite import call_kinds
from quadcbf.bench.suite import default_controller
from quadcbf.bench.suite import prepare_memory
from quadcbf.bench.suite import record
from quadcbf.bench.suite import time_compiled_kind
from quadcbf.bench.suite import time_python
from quadcbf.kernels.barriers import barrier_rows
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.regions import views


def profile(obstacles: int = 15, samples: int = 100) -> list[tuple[str, float]]:
    """``(piece, median µs)`` of the pieces of a control step with ``obstacles`` moving
    obstacles (module docstring)."""
    rec = record(bench_scenario(obstacles), samples)
    ctrl = default_controller(rec.scenario)
    out: list[tuple[str, float]] = []
    for kind in call_kinds(rec.ticks)[:3]:
        py, _ = time_python(ctrl, kind, rec.periods)
        co, _ = time_compiled_kind(ctrl, kind, rec)
        out.append((f"{kind.name}, python-facing ({kind.does})", py.median_us))
        out.append((f"{kind.name}, compiled", co.median_us))
        out.append((f"{kind.name}, the call from Python", py.median_us - co.median_us))
    ctrl.ensure_capacity(rec.obstacles)
    G, c, h = views(ctrl.scratch_f, ctrl.scratch_i)[:3]
    keep = views(ctrl.scratch_f, ctrl.scratch_i)[14]

    def rows(p: Period) -> object:
        return barrier_rows(
            p.states[0], p.snapshots[0].table, ctrl.params, ctrl.flags, math.inf, G, c, h, keep
        )

    out.append(("barrier rows alone (kernel called from Python)",
                summarize(time_calls(rows, rec.periods, warmup=1, repeats=3)).median_us))
    pos: list[float] = []
    att: list[float] = []
    for p in rec.periods:
        prepare_memory(ctrl.memory, p.accel)
        command = ctrl.step(p.times[0], p.states[0], p.snapshots[0], "full")
        pos.append(float(command.memory[Memory.POS_SOLVE_TIME]))
        att.append(float(command.memory[Memory.ATT_SOLVE_TIME]))
    out.append(("position QP solves inside the full step (cycle counter)",
                float(np.nanmedian(pos) * 1e6)))
    out.append(("attitude QP solves inside the full step (cycle counter)",
                float(np.nanmedian(att) * 1e6)))
    return out


def format_profile(rows: list[tuple[str, float]]) -> str:
    """The profile as a table."""
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v:8.2f} µs" for k, v in rows)
