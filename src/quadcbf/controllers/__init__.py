"""Controllers: the hierarchical CLF-CBF-QP controller over the kernels, its references and
its diagnostics."""

from quadcbf.controllers.diagnostics import Fallback, LayerDiagnostics
from quadcbf.controllers.hierarchical import Command, HierarchicalController
from quadcbf.controllers.reference import Reference, SetPoint, StraightLine

__all__ = [
    "Command",
    "Fallback",
    "HierarchicalController",
    "LayerDiagnostics",
    "Reference",
    "SetPoint",
    "StraightLine",
]
