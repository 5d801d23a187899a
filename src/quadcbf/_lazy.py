"""Lazy exports of a package (PEP 562): a public name is imported from the module that
defines it the first time it is asked for, not when the package is imported.

So that importing one light submodule (``quadcbf.errors``, ``quadcbf.scenarios.loader``)
does not import everything its package exports (numba, the compiled kernels, scipy).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from importlib import import_module
from typing import Any


def lazy_exports(
    package: str, exports: dict[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package`` (its ``__name__``): ``exports``
    maps each public name to the module that defines it. A name is imported on first use
    and then kept in the package, so it is looked up once."""

    def attribute(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module '{package}' has no attribute '{name}'")
        value = getattr(import_module(module), name)
        setattr(sys.modules[package], name, value)
        return value

    def names() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(exports))

    return attribute, names
