"""The Riccati matrix of the control Lyapunov functions of both layers.

For ``k`` independent axes with error ``e`` (k-vector), ``ė`` and relative-degree-two input
``w = ë`` the error system is ``η̇ = Aη + Bw`` with ``η = [e; ė]``. ``P₂`` solves the
continuous algebraic Riccati equation of one axis

    A₂ᵀP₂ + P₂A₂ - P₂B₂R⁻¹B₂ᵀP₂ + Q = 0,   A₂ = [[0, 1], [0, 0]],  B₂ = [0, 1]ᵀ,

and ``P = P₂ ⊗ I_k``, so that

    V  = p₁₁|e|² + 2p₁₂ eᵀė + p₂₂|ė|²
    V̇  = 2ėᵀ(p₁₁e + p₁₂ė) + 2wᵀ(p₁₂e + p₂₂ė).

The CLF condition ``V̇ + γV <= δ`` is linear in ``w``: ``Lᵀw <= c + δ`` with
``L = 2(p₁₂e + p₂₂ė)`` and ``c = -γV - 2ėᵀ(p₁₁e + p₁₂ė)``: the CLF row of both layers,
written once in :mod:`quadcbf.kernels.clf`, with ``Q = diag(q_pos,
q_vel)`` and ``R = r`` from the settings.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_continuous_are

Array = NDArray[np.float64]


@lru_cache(maxsize=64)
def care_double_integrator(q_pos: float, q_vel: float, r: float) -> tuple[float, float, float]:
    """``(p₁₁, p₁₂, p₂₂)`` of the CARE solution of one double-integrator axis (cached: the
    same settings give the same matrix, and scipy's solve costs milliseconds when BLAS
    threads compete in a process pool)."""
    A2 = np.array([[0.0, 1.0], [0.0, 0.0]])
    B2 = np.array([[0.0], [1.0]])
    P = solve_continuous_are(A2, B2, np.diag([q_pos, q_vel]), np.array([[r]]))
    return float(P[0, 0]), float(P[0, 1]), float(P[1, 1])
