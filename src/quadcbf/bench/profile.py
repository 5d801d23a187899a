"""Where the time of one default-path control step goes (``quadcbf bench --profile``).

Each piece of a full hierarchical step is timed on its own over the same recorded states
as the latency benchmark, and set beside the compiled fast path's step (the same step with
no interpreter in the way).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from quadcbf.bench.harness import time_calls
from quadcbf.bench.suite import bench_scenario, full_step_controller, record
from quadcbf.controllers import assembly as kernels
from quadcbf.controllers.mapping import virtual_to_physical
from quadcbf.qp.backends import solve_daqp_buffers
from quadcbf.scenarios import resolve


def profile(obstacles: int = 15, samples: int = 200) -> list[tuple[str, float]]:
    """``(piece, median µs)`` of a full step with ``obstacles`` moving obstacles."""
    sc = resolve(bench_scenario(obstacles))
    inputs = record(sc, 3.0, max(3000 // samples, 1))[:samples]
    ctrl = full_step_controller(sc)
    pos, att = ctrl.position, ctrl.attitude
    out: list[tuple[str, float]] = []

    def timed(label: str, fn: Any, data: Any = inputs) -> None:
        out.append((label, time_calls(fn, data).median_us))

    timed("full step (HierarchicalController.step)", lambda s: ctrl.step(*s))
    timed("barrier rows + selection (numba)", lambda s: pos.fill_rows(s[1], s[2]))

    def position_layer(s: Any) -> object:
        return pos.solve(s[0], s[1], s[2], pos.fill_rows(s[1], s[2]))

    timed("position layer (rows + assembly + DAQP + diagnostics)", position_layer)

    def attitude_layer(s: Any) -> object:
        return att.solve(s[1], 3.0, 0.05, pos.fill_rows(s[1], s[2]))

    timed("attitude layer (rows + assembly + DAQP + diagnostics)", attitude_layer)
    timed(
        "mapping",
        lambda s: virtual_to_physical(np.array([0.1, 0.2]), float(s[1][4]), 0.3, 9.81),
    )
    buffers = []
    for t, x, snap in inputs:
        rows = pos.fill_rows(x, snap)
        q = pos._qp3
        p_ref, v_ref, a_ref = pos.reference.state(t)
        m, _ = kernels.position_qp(
            x,
            p_ref,
            v_ref,
            a_ref,
            pos._qp_params,
            True,
            0,
            1.0,
            rows.count,
            rows.G,
            rows.c,
            rows.keep,
            q.H,
            q.f,
            q.A,
            q.bu,
            q.bl,
            q.rows,
        )
        buffers.append(
            (
                q.H.copy(),
                q.f.copy(),
                q.A[:m].copy(),
                q.bu[: 3 + m].copy(),
                q.bl[: 3 + m].copy(),
                np.zeros(3 + m, dtype=np.int32),
            )
        )
    timed("DAQP on the position QP, called from Python", lambda b: solve_daqp_buffers(*b), buffers)
    try:
        from quadcbf.fast import fly_fast

        log = fly_fast(sc.model_copy(update={"duration": 3.0})).log
        out.append(
            ("fast path: the whole step compiled", float(np.nanmedian(log["step_time"]) * 1e6))
        )
    except Exception as exc:  # pragma: no cover - the fast path is optional here
        out.append((f"fast path unavailable: {exc}", float("nan")))
    return out


def format_profile(rows: list[tuple[str, float]]) -> str:
    """The profile as a table."""
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v:8.2f} µs" for k, v in rows)
