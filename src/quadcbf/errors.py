"""The package's one exception type for bad input, and the array check that raises it."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import ArrayLike
    from numpy.typing import NDArray


class QuadcbfError(ValueError):
    """Raised for every invalid input: the message names the field and the problem.

    The CLI turns it into a one-line message on stderr and exit code 2.
    """


def finite_array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """``value`` as a float array of exactly ``shape`` with every entry finite, else a
    :class:`QuadcbfError` naming ``name`` (``expected shape ...`` or ``must be finite``)."""
    # numpy imported here: the command line imports this module before it starts the
    # process pool's fork server, and numpy takes ~0.1 s to import
    import numpy as np

    array = np.asarray(value, dtype=float)
    if array.shape != shape:
        raise QuadcbfError(f"{name}: expected shape {shape}, got {array.shape}")
    if not np.isfinite(array).all():  # the method: no dispatch wrapper (built per motion)
        raise QuadcbfError(f"{name}: must be finite")
    return array
