"""quadcbf: hierarchical CLF-CBF-QP control of a planar quadrotor through static and moving
obstacles (paper: "From Stability to Safety: CBF Control for Quadrotor Obstacle Avoidance").

Quick start::

    from quadcbf import load_scenario, run
    result = run(load_scenario("tuned"))
    print(result.metrics["min_clearance_m"])
"""

from typing import TYPE_CHECKING

from quadcbf._lazy import lazy_exports

if TYPE_CHECKING:
    from quadcbf.errors import QuadcbfError
    from quadcbf.filter import FilterResult
    from quadcbf.filter import SafetyFilter
    from quadcbf.runner import RunResult
    from quadcbf.runner import run
    from quadcbf.scenarios import Scenario
    from quadcbf.scenarios import builtin_names
    from quadcbf.scenarios import load_scenario

# imported on first use: `import quadcbf.errors` (the command line's first import) then
# does not import the flight chain, numba and the compiled kernels (~1 s)
__getattr__, __dir__ = lazy_exports(__name__, {
    "FilterResult": "quadcbf.filter",
    "QuadcbfError": "quadcbf.errors",
    "RunResult": "quadcbf.runner",
    "SafetyFilter": "quadcbf.filter",
    "Scenario": "quadcbf.scenarios",
    "builtin_names": "quadcbf.scenarios",
    "load_scenario": "quadcbf.scenarios",
    "run": "quadcbf.runner",
})

__version__ = "0.2.0.dev0"

__all__ = [
    "FilterResult",
    "QuadcbfError",
    "RunResult",
    "SafetyFilter",
    "Scenario",
    "__version__",
    "builtin_names",
    "load_scenario",
    "run",
]
