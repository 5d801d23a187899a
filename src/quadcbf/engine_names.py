"""The names of the engines that fly a flight (:mod:`quadcbf.engine`) and the ``--engine``
option that chooses one: what the command line needs to read its arguments, without
importing the engines themselves (numba, the compiled kernels)."""

from __future__ import annotations

from typing import Any
from typing import Literal

Engine = Literal["auto", "python", "compiled"]
ENGINES: tuple[str, ...] = ("auto", "python", "compiled")


def add_engine_argument(parser: Any) -> None:
    """The ``--engine`` option of every command that flies (run, campaign, sweep, bench)."""
    parser.add_argument(
        "--engine",
        choices=ENGINES,
        default="auto",
        help="auto (default): the compiled loop where it applies, else the Python loop; "
        "python: the step-by-step loop in Python (any QP backend); compiled: the whole "
        "flight in one compiled loop. Both fly the same flight",
    )
