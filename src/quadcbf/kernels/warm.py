"""Where each layer's next QP solve starts: the working set its last solve ended on, kept
by *what* its constraints are, not by where they stood in that QP.

The compiled solver can start from a working set (:func:`quadcbf.qp.compiled.solve_qp_from`)
and takes it only when its own search is certified to end on the same set, so a start
changes no bit of any answer: only how fast it comes. Between two solves of a layer the QP's
rows move (the barrier rows kept by selection come and go, and the tilt and rotor rows
after them move with them), so a set kept by constraint number would rarely fit again. It
is kept here by identity instead: a bound by its variable, a row by its row-layout
descriptor ``(kind, index)`` (:class:`~quadcbf.kernels.layout.RowKind`), each with its
side. Before a solve the identities are looked up in the QP in the buffers; a constraint
no longer there leaves the solve no start. The functions here run around every solve of
the step and take the step's regions, so they are inlined into it (``INLINED``), not called
with the whole named tuple of views.

Each QP a layer solves has its own set: the position layer's configured QP and the two QPs
of its prioritised relaxation (``memory[RELAX_STAGE]``), the attitude layer's configured and
re-weighted QPs (``memory[ATT_STAGE]``), since a tick that relaxes solves two of them in
turn. ``regions.qp_start`` holds these :data:`SLOTS` sets, then the set of the solve under
way in the solver's numbering, each :data:`~quadcbf.qp.compiled.START_SIZE` numbers (a
size, then a code a constraint: ``2 ref + 1`` on its lower side, ``2 ref`` on its upper
one, ``ref`` the variable of a bound, or ``N_MAX + kind · ROWS_PER_KIND + index`` for a
row).
"""

from __future__ import annotations

from numba import njit

from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Phase
from quadcbf.kernels.options import INLINED
from quadcbf.qp.compiled import N_MAX
from quadcbf.qp.compiled import START_SIZE

#: row identities: ``N_MAX + kind · ROWS_PER_KIND + index`` (indices are below 2²⁴)
ROWS_PER_KIND = 1 << 24
#: the QPs with a set of their own: the position layer's three stages, the attitude layer's two
POSITION_STAGES = 3
SLOTS = POSITION_STAGES + 2
#: where the solve under way keeps its set in ``regions.qp_start``
SOLVE = SLOTS * START_SIZE
#: the length of ``regions.qp_start``
REGION_SIZE = (SLOTS + 1) * START_SIZE


@njit(**INLINED)
def slot(phase, memory):  # type: ignore[no-untyped-def]
    """The slot of the QP of ``phase`` now in the buffers (module docstring)."""
    if phase == Phase.POSITION_QP.value:
        return int(memory[Memory.RELAX_STAGE])
    return POSITION_STAGES + int(memory[Memory.ATT_STAGE])


@njit(**INLINED)
def begin_solve(r, layer, n, m):  # type: ignore[no-untyped-def]
    """Write the set of slot ``layer`` (:func:`slot`) in the numbering of the QP in the
    buffers (``n`` variables, ``m`` rows) into the solve's slot; none if one of its
    constraints is not in this QP."""
    kept = r.qp_start[layer * START_SIZE : (layer + 1) * START_SIZE]
    solve = r.qp_start[SOLVE : SOLVE + START_SIZE]
    solve[0] = 0.0
    count = int(kept[0]) if kept[0] >= 1.0 else 0
    for jj in range(count):
        code = int(kept[1 + jj])
        ref = code // 2
        number = -1
        if ref < N_MAX:
            number = ref if ref < n else -1
        else:
            kind = (ref - N_MAX) // ROWS_PER_KIND
            index = (ref - N_MAX) % ROWS_PER_KIND
            for i in range(m):
                if r.qp_row_kind[i] == kind and r.qp_row_index[i] == index:
                    number = n + i
                    break
        if number < 0:
            return
        solve[1 + jj] = 2 * number + code % 2
    solve[0] = count


@njit(**INLINED)
def end_solve(r, layer, n):  # type: ignore[no-untyped-def]
    """Keep the set the solve ended on (the solve's slot, as the solver left it) as slot
    ``layer``'s, by identity."""
    kept = r.qp_start[layer * START_SIZE : (layer + 1) * START_SIZE]
    solve = r.qp_start[SOLVE : SOLVE + START_SIZE]
    count = int(solve[0]) if solve[0] >= 1.0 else 0
    for jj in range(count):
        code = int(solve[1 + jj])
        number = code // 2
        if number < n:
            ref = number
        else:
            i = number - n
            ref = N_MAX + r.qp_row_kind[i] * ROWS_PER_KIND + r.qp_row_index[i]
        kept[1 + jj] = 2 * ref + code % 2
    kept[0] = count
