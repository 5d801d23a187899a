"""Controllers: the hierarchical CLF-CBF-QP controller over the kernels, its references and
its diagnostics."""

from quadcbf.controllers.diagnostics import Fallback
from quadcbf.controllers.diagnostics import LayerDiagnostics
from quadcbf.controllers.hierarchical import Command
from quadcbf.controllers.hierarchical import HierarchicalController
from quadcbf.controllers.reference import Reference
from quadcbf.controllers.reference import SetPoint
from quadcbf.controllers.reference import StraightLine

__all__ = [
    "Command",
    "Fallback",
    "HierarchicalController",
    "LayerDiagnostics",
    "Reference",
    "SetPoint",
    "StraightLine",
]
