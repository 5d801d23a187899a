"""Controllers: the position and attitude CLF-CBF-QPs, the mapping between them, and the
hierarchical controller that composes them."""

from quadcbf.controllers.attitude import AttitudeController
from quadcbf.controllers.diagnostics import Fallback, LayerDiagnostics
from quadcbf.controllers.hierarchical import Command, HierarchicalController
from quadcbf.controllers.mapping import virtual_to_physical
from quadcbf.controllers.position import PositionController
from quadcbf.controllers.reference import Reference, SetPoint, StraightLine

__all__ = [
    "AttitudeController",
    "Command",
    "Fallback",
    "HierarchicalController",
    "LayerDiagnostics",
    "PositionController",
    "Reference",
    "SetPoint",
    "StraightLine",
    "virtual_to_physical",
]
