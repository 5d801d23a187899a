"""The planar quadrotor of paper §II-A with two rotors and their force limits.

The maths is that of :mod:`quadcbf.kernels.plant` (which both engines run); this class
holds the plant's parameters and offers the kernels to Python callers with checked inputs.
State indices are :class:`~quadcbf.kernels.layout.State` (``x = [y, ẏ, z, ż, φ, φ̇]``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from quadcbf.controllers.params import plant_params
from quadcbf.errors import QuadcbfError
from quadcbf.errors import finite_array
from quadcbf.kernels import plant as kernels
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import State
from quadcbf.settings import VehicleParams

Vector = NDArray[np.float64]

__all__ = ["PlanarQuadrotor", "State"]


class PlanarQuadrotor:
    """Dynamics ``ÿ = -(u1/m) sin φ``, ``z̈ = -g + (u1/m) cos φ``, ``φ̈ = u2/Ixx`` (eqs. 1-3).

    Inputs ``u = (u1, u2)``: total thrust (N) and roll moment (N·m), made by two rotors,
    ``u1 = F_l + F_r``, ``u2 = l (F_r - F_l)``, each ``0 <= F <= F_max``.
    """

    def __init__(self, params: VehicleParams | None = None) -> None:
        self.params = params if params is not None else VehicleParams()
        self.packed = plant_params(self.params)

    @property
    def hover_thrust(self) -> float:
        """``u1 = m g``, the thrust that holds a level hover."""
        return self.params.mass * self.params.gravity

    def dynamics(self, x: Vector, u: Vector) -> Vector:
        """``ẋ = f(x, u)`` for the state ``[y, ẏ, z, ż, φ, φ̇]``."""
        x = finite_array("state", x, (STATE_SIZE,))
        u = finite_array("u", u, (2,))
        out = np.empty(STATE_SIZE)
        kernels.derivative(x, float(u[0]), float(u[1]), self.packed, out)
        return out

    def step(self, x: Vector, u: Vector, dt: float, substeps: int = 1) -> Vector:
        """The state after ``dt`` s with ``u`` held, by ``substeps`` RK4 steps."""
        if not (np.isfinite(dt) and dt > 0):
            raise QuadcbfError(f"dt: must be finite and positive, got {dt}")
        if substeps < 1:
            raise QuadcbfError(f"substeps: must be at least 1, got {substeps}")
        out = finite_array("state", x, (STATE_SIZE,)).copy()
        u = finite_array("u", u, (2,))
        kernels.integrate(out, float(u[0]), float(u[1]), dt / substeps, int(substeps), self.packed)
        return out

    def rotor_forces(self, u: Vector) -> Vector:
        """``(F_l, F_r) = ((u1 - u2/l)/2, (u1 + u2/l)/2)``."""
        u = finite_array("u", u, (2,))
        return np.array(kernels.rotor_forces(float(u[0]), float(u[1]), self.packed))

    def inputs_from_rotor_forces(self, forces: Vector) -> Vector:
        """``(u1, u2) = (F_l + F_r, l (F_r - F_l))``."""
        f = finite_array("forces", forces, (2,))
        return np.array([f[0] + f[1], self.params.arm_length * (f[1] - f[0])])

    def saturate(self, u: Vector) -> tuple[Vector, bool]:
        """Clip each rotor force to ``[0, F_max]``; returns the applied input and whether it
        was clipped (an actuator saturation, which the simulator counts)."""
        u = finite_array("u", u, (2,))
        u1, u2, clipped = kernels.saturate(float(u[0]), float(u[1]), self.packed)
        return np.array([u1, u2]), bool(clipped)
