"""Riccati-based control Lyapunov function of a double-integrator error (DESIGN §1).

For ``k`` independent axes with error ``e`` (k-vector), ``ė`` and relative-degree-two input
``w = ë`` the error system is ``η̇ = Aη + Bw`` with ``η = [e; ė]``. ``P₂`` solves the
continuous algebraic Riccati equation of one axis

    A₂ᵀP₂ + P₂A₂ - P₂B₂R⁻¹B₂ᵀP₂ + Q = 0,   A₂ = [[0, 1], [0, 0]],  B₂ = [0, 1]ᵀ,

and ``P = P₂ ⊗ I_k``, so that

    V  = p₁₁|e|² + 2p₁₂ eᵀė + p₂₂|ė|²
    V̇  = 2ėᵀ(p₁₁e + p₁₂ė) + 2wᵀ(p₁₂e + p₂₂ė).

The CLF condition ``V̇ + γV <= δ`` is linear in ``w``: ``Lᵀw <= c + δ`` with
``L = 2(p₁₂e + p₂₂ė)`` and ``c = -γV - 2ėᵀ(p₁₁e + p₁₂ė)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_continuous_are

from quadcbf.settings import CLFSettings

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CLFConstraint:
    """``Lᵀ w <= c + δ``: the CLF condition on the input ``w`` (the error's second derivative)."""

    L: Array
    c: float
    V: float


@lru_cache(maxsize=64)
def care_double_integrator(q_pos: float, q_vel: float, r: float) -> tuple[float, float, float]:
    """``(p₁₁, p₁₂, p₂₂)`` of the CARE solution of one double-integrator axis (cached: the
    same settings give the same matrix, and scipy's solve costs milliseconds when BLAS
    threads compete in a process pool)."""
    A2 = np.array([[0.0, 1.0], [0.0, 0.0]])
    B2 = np.array([[0.0], [1.0]])
    P = solve_continuous_are(A2, B2, np.diag([q_pos, q_vel]), np.array([[r]]))
    return float(P[0, 0]), float(P[0, 1]), float(P[1, 1])


class RiccatiCLF:
    """``V = ηᵀ(P₂ ⊗ I)η`` with ``P₂`` from the CARE of a double integrator."""

    def __init__(self, settings: CLFSettings) -> None:
        self.settings = settings
        self.gamma = settings.gamma
        B2 = np.array([[0.0], [1.0]])
        Q = np.diag([settings.q_pos, settings.q_vel])
        self.p11, self.p12, self.p22 = care_double_integrator(
            settings.q_pos, settings.q_vel, settings.r
        )
        self.P2: Array = np.array([[self.p11, self.p12], [self.p12, self.p22]])
        # Rate that the LQR law u = -R⁻¹BᵀPη itself achieves: V̇ <= -γ* V.
        K = (B2.T @ self.P2) / settings.r
        M = Q + self.P2 @ B2 @ K
        self.lqr_rate = float(np.min(np.linalg.eigvalsh(M)) / np.max(np.linalg.eigvalsh(self.P2)))

    def value(self, e: Array, edot: Array) -> float:
        """``V = p₁₁|e|² + 2p₁₂ eᵀė + p₂₂|ė|²``."""
        return float(self.p11 * (e @ e) + 2.0 * self.p12 * (e @ edot) + self.p22 * (edot @ edot))

    def derivative(self, e: Array, edot: Array, w: Array) -> float:
        """``V̇ = 2ėᵀ(p₁₁e + p₁₂ė) + 2wᵀ(p₁₂e + p₂₂ė)`` for error acceleration ``w``."""
        return float(
            2.0 * (edot @ (self.p11 * e + self.p12 * edot))
            + 2.0 * (w @ (self.p12 * e + self.p22 * edot))
        )

    def constraint(self, e: Array, edot: Array) -> CLFConstraint:
        """The linear form of ``V̇ + γV <= δ`` in ``w``: ``Lᵀw <= c + δ``."""
        V = self.value(e, edot)
        L = 2.0 * (self.p12 * e + self.p22 * edot)
        c = -self.gamma * V - 2.0 * float(edot @ (self.p11 * e + self.p12 * edot))
        return CLFConstraint(L=L, c=c, V=V)
