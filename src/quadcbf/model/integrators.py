"""Fixed-step explicit integration of ``ẋ = f(x, u)`` with the input held constant."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]


def rk4_step(f: Callable[[Vector, Vector], Vector], x: Vector, u: Vector, dt: float) -> Vector:
    """One classical Runge-Kutta step of ``ẋ = f(x, u)`` with zero-order-held ``u``.

    ``k1 = f(x)``, ``k2 = f(x + dt/2 k1)``, ``k3 = f(x + dt/2 k2)``, ``k4 = f(x + dt k3)``,
    ``x⁺ = x + dt/6 (k1 + 2k2 + 2k3 + k4)``; local error ``O(dt⁵)``.
    """
    k1 = f(x, u)
    k2 = f(x + 0.5 * dt * k1, u)
    k3 = f(x + 0.5 * dt * k2, u)
    k4 = f(x + dt * k3, u)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
