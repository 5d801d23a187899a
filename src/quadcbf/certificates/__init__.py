"""Certificates: control Lyapunov and barrier functions with the linear constraints they
impose on a QP's decision variables."""

from quadcbf.certificates.cbf import (
    BarrierRows,
    obstacle_barriers,
    stack_barriers,
    tilt_barrier,
    wall_barriers,
)
from quadcbf.certificates.clf import CLFConstraint, RiccatiCLF

__all__ = [
    "BarrierRows",
    "CLFConstraint",
    "RiccatiCLF",
    "obstacle_barriers",
    "stack_barriers",
    "tilt_barrier",
    "wall_barriers",
]
