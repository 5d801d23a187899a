"""The plant: the planar quadrotor and its state layout (a module boundary: nothing outside
:mod:`quadcbf.model` and :mod:`quadcbf.kernels` indexes the state by number)."""

from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.model.plant import State

__all__ = ["PlanarQuadrotor", "State"]
