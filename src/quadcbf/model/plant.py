"""The planar quadrotor of paper §II-A with two rotors and their force limits."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from quadcbf.settings import VehicleParams

Vector = NDArray[np.float64]

# State layout x = [y, ẏ, z, ż, φ, φ̇].
Y, VY, Z, VZ, PHI, OMEGA = range(6)


class PlanarQuadrotor:
    """Dynamics ``ÿ = -(u1/m) sin φ``, ``z̈ = -g + (u1/m) cos φ``, ``φ̈ = u2/Ixx`` (eqs. 1-3).

    Inputs ``u = (u1, u2)``: total thrust (N) and roll moment (N·m), made by two rotors,
    ``u1 = F_l + F_r``, ``u2 = l (F_r - F_l)``, each ``0 <= F <= F_max``.
    """

    def __init__(self, params: VehicleParams | None = None) -> None:
        self.params = params if params is not None else VehicleParams()
        p = self.params
        self.m = p.mass
        self.Ixx = p.inertia
        self.l = p.arm_length
        self.g = p.gravity
        self.f_max = p.max_rotor_force

    @property
    def hover_thrust(self) -> float:
        """``u1 = m g``, the thrust that holds a level hover."""
        return self.m * self.g

    def dynamics(self, x: Vector, u: Vector) -> Vector:
        """``ẋ = f(x, u)`` for the state ``[y, ẏ, z, ż, φ, φ̇]``."""
        u1, u2 = float(u[0]), float(u[1])
        phi = x[PHI]
        return np.array(
            [
                x[VY],
                -(u1 / self.m) * math.sin(phi),
                x[VZ],
                -self.g + (u1 / self.m) * math.cos(phi),
                x[OMEGA],
                u2 / self.Ixx,
            ]
        )

    def rotor_forces(self, u: Vector) -> Vector:
        """``(F_l, F_r) = ((u1 - u2/l)/2, (u1 + u2/l)/2)``."""
        d = float(u[1]) / self.l
        return np.array([0.5 * (u[0] - d), 0.5 * (u[0] + d)])

    def inputs_from_rotor_forces(self, forces: Vector) -> Vector:
        """``(u1, u2) = (F_l + F_r, l (F_r - F_l))``."""
        return np.array([forces[0] + forces[1], self.l * (forces[1] - forces[0])])

    def saturate(self, u: Vector) -> tuple[Vector, bool]:
        """Clip each rotor force to ``[0, F_max]``; returns the applied input and whether it
        was clipped (an actuator saturation, which the simulator counts)."""
        forces = self.rotor_forces(u)
        clipped = np.clip(forces, 0.0, self.f_max)
        excess = float(np.max(np.abs(clipped - forces)))
        if excess <= 1e-9 * self.m * self.g:
            return np.asarray(u, dtype=float), False
        return self.inputs_from_rotor_forces(clipped), True
