"""quadcbf: hierarchical CLF-CBF-QP control of a planar quadrotor through static and moving
obstacles (paper: "From Stability to Safety: CBF Control for Quadrotor Obstacle Avoidance").

Quick start::

    from quadcbf import load_scenario, run
    result = run(load_scenario("tuned"))
    print(result.metrics["min_clearance_m"])
"""

from quadcbf.errors import QuadcbfError
from quadcbf.filter import FilterResult
from quadcbf.filter import SafetyFilter
from quadcbf.runner import RunResult
from quadcbf.runner import run
from quadcbf.scenarios import Scenario
from quadcbf.scenarios import builtin_names
from quadcbf.scenarios import load_scenario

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
