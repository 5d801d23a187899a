"""Whether every entry of an array is finite: the check of the step's inputs (state and
obstacle table), written once for compiled code and Python alike.

In compiled code a C-contiguous array is read as one flat run with no early exit, which
LLVM vectorises (a 10⁴-obstacle table: ~13 µs against ~52 µs for the row-by-row loop with
an early return; docs/performance.md); any other layout is read row by row.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import types
from numba.extending import overload


def all_finite(values: Any) -> bool:
    """Whether every entry of the 1-D or 2-D array ``values`` is finite (no NaN, no ±inf)."""
    return bool(np.all(np.isfinite(values)))


#: as :data:`~quadcbf.kernels.options.UNCOUNTED` (an overload is cached with its caller)
_COMPILED: dict[str, Any] = {"_nrt": False, "error_model": "numpy"}


@overload(all_finite, jit_options=_COMPILED)  # type: ignore[arg-type]
def _all_finite_compiled(values):  # type: ignore[no-untyped-def]
    if not isinstance(values, types.Array):
        return None
    if values.layout == "C":

        def flat_run(values):  # type: ignore[no-untyped-def]
            entries = values.reshape(values.size)
            bad = False
            for i in range(entries.size):
                bad |= not math.isfinite(entries[i])
            return not bad

        return flat_run
    if values.ndim == 1:

        def strided_vector(values):  # type: ignore[no-untyped-def]
            for i in range(values.shape[0]):  # noqa: SIM110 (a loop numba compiles)
                if not math.isfinite(values[i]):
                    return False
            return True

        return strided_vector
    if values.ndim == 2:

        def strided_table(values):  # type: ignore[no-untyped-def]
            for j in range(values.shape[0]):
                for col in range(values.shape[1]):
                    if not math.isfinite(values[j, col]):
                        return False
            return True

        return strided_table
    return None
