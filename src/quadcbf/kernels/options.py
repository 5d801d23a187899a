"""numba's options for the kernels, declared once (``@njit(**UNCOUNTED)``).

numba counts references to every array it passes or slices, with an atomic add and
subtract; in a control step those took over half the time. A kernel that allocates no
array needs none of it, so the step's kernels, the barrier rows, the QP solver and the plant
are compiled :data:`UNCOUNTED` (``_nrt=False``). A kernel that allocates is
:data:`COUNTED` (``_nrt=True``) and must not return an array to an uncounted caller.
Callees that say neither inherit their caller's choice (numba's rule), so a new kernel that
allocates must say :data:`COUNTED`. :data:`INLINED` is :data:`UNCOUNTED` inlined into every
caller by numba itself: for the solver's one-line helpers (a constraint's bound, its value
at ``x``, its scale): called, they made a polish 0.74-0.96 µs, inlined 0.49-0.54 µs
(docs/performance.md).
"""

from __future__ import annotations

from typing import Any

#: no reference counting: for kernels that allocate no array
UNCOUNTED: dict[str, Any] = {"cache": True, "error_model": "numpy", "_nrt": False}
#: numba's reference counting: for kernels that allocate arrays
COUNTED: dict[str, Any] = {"cache": True, "error_model": "numpy", "_nrt": True}
#: :data:`UNCOUNTED`, and inlined into every caller (numba's ``inline="always"``)
INLINED: dict[str, Any] = {**UNCOUNTED, "inline": "always"}
