"""The world the vehicle flies in: the arena and its obstacles, as functions of time."""

from quadcbf.world.arena import Arena
from quadcbf.world.motion import (
    ConstantVelocity,
    Motion,
    Sinusoid,
    Static,
    Waypoints,
)
from quadcbf.world.obstacles import Obstacle, ObstacleField, ObstacleSnapshot

__all__ = [
    "Arena",
    "ConstantVelocity",
    "Motion",
    "Obstacle",
    "ObstacleField",
    "ObstacleSnapshot",
    "Sinusoid",
    "Static",
    "Waypoints",
]
