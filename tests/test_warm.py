"""Where each QP's next solve starts (``quadcbf.kernels.warm``): a working set kept by what
its constraints are is found again where the rows moved to, a set with a constraint the new
QP lacks gives no start, each QP keeps its own set, and a controller's reset forgets them.
(That a start changes no answer is ``tests/test_compiled_qp.py``'s.)"""

from __future__ import annotations

import numpy as np

from kernel_buffers import regions
from quadcbf.controllers import HierarchicalController
from quadcbf.controllers import SetPoint
from quadcbf.kernels import warm
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Phase
from quadcbf.kernels.layout import RowKind
from quadcbf.kernels.regions import views
from quadcbf.qp.compiled import START_SIZE
from quadcbf.settings import ControllerSettings
from quadcbf.settings import VehicleParams
from quadcbf.world import Arena

N = 4  # the attitude QP's variables


def controller() -> HierarchicalController:
    return HierarchicalController(ControllerSettings(), VehicleParams(),
                                  SetPoint(np.array([5.0, 5.0])), Arena())


def lay_out(ctrl: HierarchicalController, rows: list[tuple[RowKind, int]]) -> None:
    """The row-layout descriptor of a QP with ``rows``."""
    r = regions(ctrl)
    for i, (kind, index) in enumerate(rows):
        r.qp_row_kind[i] = kind.value
        r.qp_row_index[i] = index


def solve_slot(ctrl: HierarchicalController) -> np.ndarray:
    return regions(ctrl).qp_start[warm.SOLVE : warm.SOLVE + START_SIZE]


def code(number: int, lower: bool) -> float:
    return float(2 * number + (1 if lower else 0))


def test_a_set_is_found_again_where_its_rows_moved() -> None:
    ctrl = controller()
    r = views(ctrl.scratch_f, ctrl.scratch_i)
    # a QP [CLF, obstacle 3, obstacle 7, tilt, rotor 0, rotor 1] ends on: the slack's bound
    # (variable 3, lower), obstacle 7 (row 2, lower), rotor 1 (row 5, upper)
    before = [(RowKind.CLF, 0), (RowKind.OBSTACLE, 3), (RowKind.OBSTACLE, 7), (RowKind.TILT, 0),
              (RowKind.ROTOR, 0), (RowKind.ROTOR, 1)]
    lay_out(ctrl, before)
    solve_slot(ctrl)[:4] = [3, code(3, True), code(N + 2, True), code(N + 5, False)]
    warm.end_solve(r, 4, N)
    # the next QP keeps obstacle 1 as well: the rows after it move down by one
    after = [(RowKind.CLF, 0), (RowKind.OBSTACLE, 1), (RowKind.OBSTACLE, 3),
             (RowKind.OBSTACLE, 7), (RowKind.TILT, 0), (RowKind.ROTOR, 0), (RowKind.ROTOR, 1)]
    lay_out(ctrl, after)
    solve_slot(ctrl)[:] = 0.0
    warm.begin_solve(r, 4, N, len(after))
    np.testing.assert_array_equal(
        solve_slot(ctrl)[:4], [3, code(3, True), code(N + 3, True), code(N + 6, False)]
    )
    # another QP's slot holds nothing
    warm.begin_solve(r, 3, N, len(after))
    assert solve_slot(ctrl)[0] == 0.0


def test_a_set_with_a_row_the_new_qp_lacks_gives_no_start() -> None:
    ctrl = controller()
    r = views(ctrl.scratch_f, ctrl.scratch_i)
    lay_out(ctrl, [(RowKind.CLF, 0), (RowKind.OBSTACLE, 3), (RowKind.TILT, 0)])
    solve_slot(ctrl)[:3] = [2, code(2, True), code(N + 1, True)]
    warm.end_solve(r, 3, N)
    lay_out(ctrl, [(RowKind.CLF, 0), (RowKind.OBSTACLE, 4), (RowKind.TILT, 0)])
    warm.begin_solve(r, 3, N, 3)
    assert solve_slot(ctrl)[0] == 0.0  # obstacle 3's row is gone
    # a bound of a variable the new QP does not have (3 variables)
    warm.begin_solve(r, 3, 3, 3)
    assert solve_slot(ctrl)[0] == 0.0


def test_each_qp_has_its_slot_and_a_reset_forgets_them() -> None:
    memory = np.zeros(len(Memory))
    slots = set()
    for stage in range(warm.POSITION_STAGES):
        memory[Memory.RELAX_STAGE] = stage
        slots.add(warm.slot(Phase.POSITION_QP.value, memory))
    for stage in range(2):
        memory[Memory.ATT_STAGE] = stage
        slots.add(warm.slot(Phase.ATTITUDE_QP.value, memory))
    assert slots == set(range(warm.SLOTS))
    ctrl = controller()
    regions(ctrl).qp_start[:] = 1.0
    ctrl.reset()
    assert not regions(ctrl).qp_start.any()
