"""The compiled fast path for campaigns (numba): the same flights as the default path.

- :func:`run_fast` / :func:`fly_fast`: a scenario flown in one compiled loop, returning the
  default path's :class:`~quadcbf.runner.RunResult` / :class:`~quadcbf.simulator.SimulationResult`;
- :func:`check_supported`: raises :class:`~quadcbf.errors.QuadcbfError` for a setting the
  fast path does not implement;
- :mod:`quadcbf.fast.qp`: the exact small dense QP solver it uses (validated against DAQP).

See ``docs/fast-path.md``.
"""

from quadcbf.fast import assembly as _assembly
from quadcbf.fast import clock as _clock
from quadcbf.fast import loop as _loop
from quadcbf.fast import motion as _motion
from quadcbf.fast import qp as _qp
from quadcbf.fast._cache import refresh as _refresh
from quadcbf.fast.flight import check_supported, fly_fast, run_fast, warm_up
from quadcbf.fast.qp import solve as solve_qp

_refresh(
    getattr(mod, name)
    for mod in (_assembly, _clock, _loop, _motion, _qp)
    for name in dir(mod)
    if hasattr(getattr(mod, name), "_cache")
)

__all__ = ["check_supported", "fly_fast", "run_fast", "solve_qp", "warm_up"]
