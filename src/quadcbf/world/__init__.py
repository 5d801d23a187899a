"""The world the vehicle flies in: the arena and its obstacles, as functions of time."""

from quadcbf.world.arena import Arena
from quadcbf.world.motion import ConstantVelocity
from quadcbf.world.motion import Motion
from quadcbf.world.motion import Sinusoid
from quadcbf.world.motion import Static
from quadcbf.world.motion import Waypoints
from quadcbf.world.obstacles import Obstacle
from quadcbf.world.obstacles import ObstacleField
from quadcbf.world.obstacles import ObstacleSnapshot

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
