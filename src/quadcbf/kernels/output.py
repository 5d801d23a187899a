"""What one control step hands back to Python, in one float array.

After a step the controller's memory, the barrier values of this step and the position
layer's active set live in buffers the next step overwrites. :func:`write_output` copies
them, in one pass of compiled code, into a fresh array ``out`` owned by the step's answer
(:class:`quadcbf.controllers.hierarchical.Command`):

- ``out[:MEMORY_SIZE]``: the memory (:class:`~.layout.Memory`);
- then ``count = memory[POS_N_ACTIVE]`` row kinds (:class:`~.layout.RowKind`) and ``count``
  row indices of the constraints active at the position layer's last answer (small
  integers, exact in floats);
- then the ``n_values`` barrier values (``n`` obstacles, then the four sides of the arena).

Every offset follows from ``out`` itself and ``n_values``; :func:`output_size` is the
length that holds any step of a controller of a given capacity.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from quadcbf.kernels.layout import MEMORY_SIZE
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.regions import qp_rows_max


def output_size(capacity: int) -> int:
    """The length of ``out`` for ``capacity`` barrier rows: the memory, at most
    ``qp_rows_max(capacity)`` active constraints (kind and index each), ``capacity`` values."""
    return MEMORY_SIZE + 2 * int(qp_rows_max(capacity)) + capacity


def active_span(out: NDArray[np.float64]) -> tuple[int, int]:
    """``(start, count)`` of the active set's row kinds in ``out`` (the row indices follow
    them; the barrier values start at ``start + 2 * count``)."""
    return MEMORY_SIZE, int(out[Memory.POS_N_ACTIVE])


@njit(cache=True, error_model="numpy", inline="always")
def output_fits(memory, n_values, out):  # type: ignore[no-untyped-def]
    """Whether ``out`` holds the answer :func:`write_output` would write."""
    return out.shape[0] >= MEMORY_SIZE + 2 * int(memory[Memory.POS_N_ACTIVE]) + n_values


@njit(cache=True, error_model="numpy", inline="always")
def write_output(memory, values, active_kind, active_index, n_values, out):  # type: ignore[no-untyped-def]
    """Copy the memory, the active set and ``values[:n_values]`` into ``out`` (module
    docstring)."""
    for i in range(MEMORY_SIZE):
        out[i] = memory[i]
    count = int(memory[Memory.POS_N_ACTIVE])
    at = MEMORY_SIZE
    for i in range(count):
        out[at + i] = active_kind[i]
        out[at + count + i] = active_index[i]
    at += 2 * count
    for i in range(n_values):
        out[at + i] = values[i]
