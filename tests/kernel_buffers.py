"""Test helpers around a :class:`HierarchicalController`'s kernel buffers: the QP that the
step state machine (:mod:`quadcbf.kernels.step`) leaves in them, and a driver of
``begin``/``advance`` that lets a test look at (or edit) each QP before it is solved."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from quadcbf.controllers import HierarchicalController
from quadcbf.controllers.hierarchical import tight_rows
from quadcbf.kernels import attitude
from quadcbf.kernels import position
from quadcbf.kernels import step as kernel
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Phase
from quadcbf.kernels.layout import StepPart
from quadcbf.kernels.regions import views
from quadcbf.qp import QP
from quadcbf.qp import buffer_solver
from quadcbf.qp.compiled import multipliers
from quadcbf.qp.compiled import solve_qp
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]


class Regions(NamedTuple):
    """The named regions of :func:`quadcbf.kernels.regions.views`."""

    rows_G: Array  # noqa: N815
    rows_c: Array
    rows_h: Array
    values: Array
    qp_hess: Array
    qp_cost: Array
    qp_A: Array  # noqa: N815
    qp_lower: Array
    qp_upper: Array
    qp_lb: Array
    qp_ub: Array
    qp_x: Array
    qp_duals: Array
    solver_f: Array
    rows_keep: NDArray[np.int64]
    qp_row_kind: NDArray[np.int64]
    qp_row_index: NDArray[np.int64]
    active_kind: NDArray[np.int64]
    active_index: NDArray[np.int64]
    solver_i: NDArray[np.int64]
    near_table: Array
    saved_memory: Array
    tick_memory: Array
    grid_real: Array
    near_index: NDArray[np.int64]
    grid_shape: NDArray[np.int64]
    grid_starts: NDArray[np.int64]
    grid_order: NDArray[np.int64]
    qp_start: Array


def regions(ctrl: HierarchicalController) -> Regions:
    return Regions(*views(ctrl.scratch_f, ctrl.scratch_i))


def held_qp(ctrl: HierarchicalController) -> QP:
    """A copy of the QP in the buffers (``memory[QP_N]`` variables, ``memory[QP_M]`` rows)."""
    r = regions(ctrl)
    n, m = int(ctrl.memory[Memory.QP_N]), int(ctrl.memory[Memory.QP_M])
    return QP(
        np.diag(r.qp_hess[:n]), r.qp_cost[:n].copy(), r.qp_A[:m, :n].copy(),
        r.qp_lower[:m].copy(), r.qp_upper[:m].copy(), r.qp_lb[:n].copy(), r.qp_ub[:n].copy(),
    )


def begin(
    ctrl: HierarchicalController, t: float, x: Array, snap: ObstacleSnapshot, part: StepPart
) -> int:
    """``kernels.step.begin`` on the controller's arrays with ``part``; returns the phase."""
    ctrl.ensure_capacity(snap.count)
    ctrl.memory[Memory.STEP_PART] = float(part.value)
    return int(
        kernel.begin(
            float(t), np.asarray(x, dtype=float), snap.table, ctrl.params, ctrl.flags,
            ctrl.memory, ctrl.scratch_f, ctrl.scratch_i,
        )
    )


def reassemble(ctrl: HierarchicalController, x: Array) -> None:
    """Assemble the current phase's QP again (after a test edited memory or ``rows_keep``)."""
    r = regions(ctrl)
    mem = ctrl.memory
    n_rows = int(mem[Memory.ROW_COUNT])
    args = (np.asarray(x, dtype=float), mem, ctrl.params, ctrl.flags, n_rows, r)
    if mem[Memory.PHASE] == Phase.POSITION_QP:
        n, m, _V = position.assemble(*args)
        mem[Memory.QP_N], mem[Memory.QP_M] = n, m
    else:
        m, _V, _h = attitude.assemble(*args)
        mem[Memory.QP_N], mem[Memory.QP_M] = 4, m


def position_qp(
    ctrl: HierarchicalController, t: float, x: Array, snap: ObstacleSnapshot,
    relaxed_weight: float | None = None,
) -> QP:
    """The first position QP of a step at ``(t, x)`` (after a reset); with
    ``relaxed_weight`` the relaxed QP (a separate barrier slack of that weight)."""
    ctrl.reset()
    assert begin(ctrl, t, x, snap, StepPart.FULL) == Phase.POSITION_QP
    if relaxed_weight is not None:
        from quadcbf.kernels.layout import SlackMode

        ctrl.memory[Memory.QP_SLACK_MODE] = SlackMode.SEPARATE.value
        ctrl.memory[Memory.QP_SLACK_WEIGHT] = relaxed_weight
        reassemble(ctrl, x)
    return held_qp(ctrl)


def attitude_qp(
    ctrl: HierarchicalController, t: float, x: Array, snap: ObstacleSnapshot,
    u1d: float, phi_d: float,
) -> QP:
    """The attitude QP at ``x`` for the desired thrust and roll ``(u1d, φ_d)``."""
    ctrl.reset()
    assert begin(ctrl, t, x, snap, StepPart.ATTITUDE) == Phase.ATTITUDE_QP
    ctrl.memory[Memory.U1D] = u1d
    ctrl.memory[Memory.PHI_D] = phi_d
    reassemble(ctrl, x)
    return held_qp(ctrl)


# a solver of the QP in the buffers: writes qp_x and qp_duals, returns the status
Solve = Callable[[HierarchicalController], int]


def compiled_solve(ctrl: HierarchicalController) -> int:
    """The compiled solver's search on the buffers (``kernels.step.control_step`` starts it from
    the last working set, which changes no bit: ``tests/test_compiled_qp.py``)."""
    from quadcbf.kernels.layout import Param

    r = regions(ctrl)
    n, m = int(ctrl.memory[Memory.QP_N]), int(ctrl.memory[Memory.QP_M])
    status = solve_qp(
        r.qp_hess, r.qp_cost, r.qp_A, r.qp_lower, r.qp_upper, r.qp_lb, r.qp_ub, n, m, r.qp_x,
        r.solver_f, r.solver_i, ctrl.params[Param.PRIMAL_TOL],
    )
    multipliers(n, m, r.solver_f, r.solver_i, r.qp_duals)
    return int(status)


def backend_solve(name: str) -> Solve:
    """A :mod:`quadcbf.qp` backend on the buffers (as the python engine calls it)."""
    solver = buffer_solver(name)

    def run(ctrl: HierarchicalController) -> int:
        r = regions(ctrl)
        n, m = int(ctrl.memory[Memory.QP_N]), int(ctrl.memory[Memory.QP_M])
        x, status, lam = solver(
            r.qp_hess, r.qp_cost, r.qp_A, r.qp_lower, r.qp_upper, r.qp_lb, r.qp_ub, n, m
        )
        r.qp_x[:n] = x
        if lam is None:
            lam = tight_rows(r.qp_A, r.qp_lower, r.qp_upper, r.qp_lb, r.qp_ub, x, n, m)
        r.qp_duals[: n + m] = lam
        return int(status)

    return run


def drive(
    ctrl: HierarchicalController,
    t: float,
    x: Array,
    snap: ObstacleSnapshot,
    solve: Solve,
    part: StepPart = StepPart.NATURAL,
    edit: Callable[[HierarchicalController], None] | None = None,
    seen: Callable[[int, QP], None] | None = None,
) -> int:
    """One control step through ``begin``/``advance`` with ``solve``; ``edit`` may change
    the buffers after ``begin`` (the QP is then assembled again), ``seen(phase, qp)`` is
    told every QP before its solve. Returns ``memory[ERROR]``."""
    x = np.asarray(x, dtype=float)
    phase = begin(ctrl, t, x, snap, part)
    if edit is not None and phase != Phase.DONE:
        edit(ctrl)
        reassemble(ctrl, x)
    while phase != Phase.DONE:
        if seen is not None:
            seen(phase, held_qp(ctrl))
        status = solve(ctrl)
        phase = int(
            kernel.advance(
                status, x, snap.table, ctrl.params, ctrl.flags, ctrl.memory,
                ctrl.scratch_f, ctrl.scratch_i,
            )
        )
    return int(ctrl.memory[Memory.ERROR])


def assert_same_qp(kernel_qp: QP, oracle_qp: QP, tol: float = 1e-12) -> None:
    """The kernel's QP is the oracle's: diagonal ``H``, ``f``, the rows in the same order
    and every bound, to ``tol`` (relative and absolute); infinite bounds where the oracle
    has them."""
    assert (kernel_qp.n, kernel_qp.m) == (oracle_qp.n, oracle_qp.m), (
        (kernel_qp.n, kernel_qp.m), (oracle_qp.n, oracle_qp.m),
    )
    assert not np.any(oracle_qp.H - np.diag(np.diag(oracle_qp.H)))  # the oracle's is diagonal
    for name in ("H", "f", "A", "lower", "upper", "lb", "ub"):
        np.testing.assert_allclose(
            getattr(kernel_qp, name), getattr(oracle_qp, name), rtol=tol, atol=tol,
            err_msg=name,
        )


def mapped_attitude_qp(
    ctrl: HierarchicalController, t: float, x: Array, snap: ObstacleSnapshot, accel: Array
) -> QP:
    """The attitude QP at ``x`` with the held virtual acceleration ``accel``, mapped to
    ``(u1d, φ_d)`` by the kernel's own mapping (as in a flight)."""
    ctrl.reset()
    ctrl.memory[Memory.ACCEL_Y], ctrl.memory[Memory.ACCEL_Z] = accel
    assert begin(ctrl, t, x, snap, StepPart.ATTITUDE) == Phase.ATTITUDE_QP
    return held_qp(ctrl)
