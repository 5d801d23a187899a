"""The Kalman filter's two steps (textbook form; Joseph-form covariance update).

    predict:  x⁻ = F x,  P⁻ = F P Fᵀ + Q
    update:   S = H P⁻ Hᵀ + R,  K = P⁻ Hᵀ S⁻¹,  x⁺ = x⁻ + K (z - H x⁻),
              P⁺ = (I - K H) P⁻ (I - K H)ᵀ + K R Kᵀ
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def predict(x: Array, p: Array, f: Array, q: Array) -> tuple[Array, Array]:
    """``(F x, F P Fᵀ + Q)``."""
    return f @ x, f @ p @ f.T + q


def update(x: Array, p: Array, z: Array, h: Array, r: Array) -> tuple[Array, Array, Array]:
    """``(x⁺, P⁺, K)`` after the measurement ``z = H x + v``, ``v ~ N(0, R)``."""
    s = h @ p @ h.T + r
    k = np.asarray(np.linalg.solve(s.T, (p @ h.T).T).T, dtype=np.float64)
    x_new = x + k @ (z - h @ x)
    i_kh = np.eye(p.shape[0]) - k @ h
    p_new = i_kh @ p @ i_kh.T + k @ r @ k.T
    return x_new, 0.5 * (p_new + p_new.T), k


def white_acceleration(dt: float, sigma: float) -> tuple[Array, Array]:
    """``(F, Q)`` of ``[position, rate]`` driven by a piecewise-constant white acceleration
    of standard deviation ``sigma``: ``F = [[1, dt], [0, 1]]``, ``Q = σ² G Gᵀ``,
    ``G = [dt²/2, dt]``."""
    f = np.array([[1.0, dt], [0.0, 1.0]])
    g = np.array([0.5 * dt * dt, dt])
    return f, sigma * sigma * np.outer(g, g)


def white_jerk(dt: float, sigma: float) -> tuple[Array, Array]:
    """``(F, Q)`` of ``[position, rate, acceleration]`` driven by a piecewise-constant white
    jerk of standard deviation ``sigma`` (the constant-acceleration model)."""
    f = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    g = np.array([dt**3 / 6.0, 0.5 * dt * dt, dt])
    return f, sigma * sigma * np.outer(g, g)
