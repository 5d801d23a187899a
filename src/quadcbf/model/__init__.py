"""Physics of the planar quadrotor: dynamics, rotor limits, integration."""

from quadcbf.model.integrators import rk4_step
from quadcbf.model.plant import PlanarQuadrotor

__all__ = ["PlanarQuadrotor", "rk4_step"]
