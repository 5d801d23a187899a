"""The compiled fast path for campaigns (numba): the same flights as the default path.

- :func:`run_fast` / :func:`fly_fast`: a scenario flown in one compiled loop, returning the
  default path's :class:`~quadcbf.runner.RunResult` / :class:`~quadcbf.simulator.SimulationResult`;
- :func:`check_supported`: raises :class:`~quadcbf.errors.QuadcbfError` for a setting the
  fast path does not implement;
- :mod:`quadcbf.fast.qp`: the exact small dense QP solver it uses (validated against DAQP).

See ``docs/fast-path.md``.
"""

from quadcbf.fast.flight import check_supported, fly_fast, run_fast, warm_up
from quadcbf.fast.qp import solve as solve_qp

__all__ = ["check_supported", "fly_fast", "run_fast", "solve_qp", "warm_up"]
