"""The package's one exception type for bad input."""

from __future__ import annotations


class QuadcbfError(ValueError):
    """Raised for every invalid input: the message names the field and the problem.

    The CLI turns it into a one-line message on stderr and exit code 2.
    """
