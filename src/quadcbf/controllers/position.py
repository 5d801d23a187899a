"""Position-level CLF-CBF-QP (paper eqs. 4-6 and 18-19, DESIGN §1).

Decision ``x = (a_y, a_z, δ[, δ_cbf])``, the virtual acceleration and slacks:

    minimise   |a|² + p δ            (or p δ² with a quadratic slack)  [+ λ δ_cbf]
    subject to Lᵀa - δ <= c_V                          CLF  V̇_p + γV_p <= δ
               G_j a [+ δ_cbf] >= c_j                   obstacle and wall HOCBFs
               ±a_y - tan(φ_max) a_z <= tan(φ_max) g    tilt bound
               -g <= a_z <= (u1_max/m) cos(φ_max) - g   thrust bounds (inner polytope)
               δ, δ_cbf >= 0.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from quadcbf.certificates import (
    BarrierRows,
    RiccatiCLF,
    obstacle_barriers,
    stack_barriers,
    wall_barriers,
)
from quadcbf.certificates.cbf import OBSTACLE
from quadcbf.controllers.diagnostics import Fallback, LayerDiagnostics
from quadcbf.controllers.reference import Reference
from quadcbf.qp import QP, QPResult, QPStatus, solve
from quadcbf.settings import PositionSettings, VehicleParams
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]
INF = math.inf
BRAKE_GAIN = 2.0


class PositionController:
    """Computes the virtual acceleration ``a = (ÿ, z̈)`` from the state and obstacles."""

    def __init__(
        self,
        settings: PositionSettings,
        vehicle: VehicleParams,
        reference: Reference,
        arena: Arena | None = None,
        solver: str = "daqp",
    ) -> None:
        self.settings = settings
        self.vehicle = vehicle
        self.reference = reference
        self.arena = arena
        self.solver = solver
        self.clf = RiccatiCLF(settings.clf)
        self.g = vehicle.gravity
        self.tan_tilt = math.tan(settings.max_tilt)
        u1_max = 2.0 * vehicle.max_rotor_force
        self.az_max = (u1_max / vehicle.mass) * math.cos(settings.max_tilt) - self.g
        self.inflation = vehicle.collision_radius + settings.safety_margin

    def barriers(self, p: Array, v: Array, obstacles: ObstacleSnapshot) -> BarrierRows:
        """The barrier rows ``G a >= c`` of every obstacle and wall, as configured."""
        s = self.settings
        parts = []
        if s.obstacle_barrier != "none":
            parts.append(
                obstacle_barriers(
                    p, v, obstacles, self.inflation, s.cbf.alpha, s.cbf.beta,
                    time_varying=s.obstacle_barrier == "time_varying",
                )
            )
        if s.wall_barrier and self.arena is not None:
            parts.append(
                wall_barriers(p, v, self.arena, self.inflation, s.cbf.alpha, s.cbf.beta)
            )
        return stack_barriers(*parts)

    def barrier_values(self, p: Array, obstacles: ObstacleSnapshot) -> tuple[Array, Array]:
        """``h`` of every obstacle (``|p - o|² - R²``) and wall (``nᵀp - d - r``) at ``p``,
        whether or not the barriers are imposed (the wall values are NaN without an arena)."""
        d = p[None, :] - obstacles.position
        R = obstacles.radius + self.inflation
        h_obs = np.einsum("ij,ij->i", d, d) - R * R
        if self.arena is None:
            return h_obs, np.full(4, np.nan)
        return h_obs, self.arena.wall_distances(p) - self.inflation

    def build_qp(
        self, t: float, state: Array, barriers: BarrierRows, cbf_slack_weight: float | None
    ) -> tuple[QP, float]:
        """Assemble the QP of the module docstring; returns it and ``V_p``."""
        s = self.settings
        p = np.array([state[0], state[2]])
        v = np.array([state[1], state[3]])
        p_ref, v_ref, a_ref = self.reference.state(t)
        clf = self.clf.constraint(p - p_ref, v - v_ref)
        n = 3 if cbf_slack_weight is None else 4
        m = 1 + barriers.count + 2
        H = np.zeros((n, n))
        H[0, 0] = H[1, 1] = 2.0
        f = np.zeros(n)
        if s.clf_slack == "linear":
            f[2] = s.clf_slack_weight
        else:
            H[2, 2] = 2.0 * s.clf_slack_weight
        if cbf_slack_weight is not None:
            f[3] = cbf_slack_weight
        A = np.zeros((m, n))
        lower = np.full(m, -INF)
        upper = np.full(m, INF)
        A[0, :2] = clf.L
        A[0, 2] = -1.0
        upper[0] = clf.c + float(clf.L @ a_ref)
        k = barriers.count
        A[1 : 1 + k, :2] = barriers.G
        if cbf_slack_weight is not None:
            A[1 : 1 + k, 3] = 1.0
        elif s.cbf_slack == "shared":
            A[1 : 1 + k, 2] = 1.0
        lower[1 : 1 + k] = barriers.c
        A[1 + k, :2] = (1.0, -self.tan_tilt)
        A[2 + k, :2] = (-1.0, -self.tan_tilt)
        upper[1 + k : 3 + k] = self.tan_tilt * self.g
        lb = np.zeros(n)
        ub = np.full(n, INF)
        lb[0], ub[0] = -INF, INF
        lb[1], ub[1] = -self.g, self.az_max
        return QP(H, f, A, lower, upper, lb, ub), clf.V

    def solve(
        self, t: float, state: Array, obstacles: ObstacleSnapshot
    ) -> tuple[Array, LayerDiagnostics]:
        """The virtual acceleration and the layer's diagnostics.

        If the configured QP is not solved, the fallbacks of :class:`Fallback` follow, each
        reported in the diagnostics (never a silent nominal input).
        """
        p = np.array([state[0], state[2]])
        v = np.array([state[1], state[3]])
        barriers = self.barriers(p, v, obstacles)
        s = self.settings
        weight = s.cbf_slack_weight if s.cbf_slack == "separate" else None
        qp, V = self.build_qp(t, state, barriers, weight)
        result = solve(qp, self.solver)
        diag = LayerDiagnostics(status=result.status, V=V, solve_time=result.solve_time)
        if result.status != QPStatus.OPTIMAL:
            qp, _ = self.build_qp(t, state, barriers, self.settings.fallback_cbf_weight)
            retry = solve(qp, self.solver)
            diag.solve_time += retry.solve_time
            if retry.status == QPStatus.OPTIMAL:
                diag.fallback = Fallback.RELAXED
                result = retry
            else:
                diag.fallback = Fallback.EMERGENCY
                return self._brake(v), diag
        x = result.x
        diag.clf_slack = max(float(x[2]), 0.0)
        if x.shape[0] > 3:
            diag.cbf_slack = max(float(x[3]), 0.0)
        elif s.cbf_slack == "shared":
            # the shared δ relaxes the barrier rows by what they are short of without it
            short = barriers.c - barriers.G @ x[:2]
            diag.cbf_slack = max(float(short.max()), 0.0) if short.size else 0.0
        diag.active = self._active(qp, result, barriers)
        return x[:2].copy(), diag

    def _brake(self, v: Array) -> Array:
        a = -BRAKE_GAIN * v
        a[1] = min(max(a[1], -self.g), self.az_max)
        lim = self.tan_tilt * (a[1] + self.g)
        a[0] = min(max(a[0], -lim), lim)
        return a

    @staticmethod
    def _active(qp: QP, result: QPResult, barriers: BarrierRows) -> tuple[str, ...]:
        Ax = qp.A @ result.x
        tol = 1e-6 * (1.0 + np.abs(np.where(np.isfinite(qp.lower), qp.lower, qp.upper)))
        hit = (np.abs(Ax - qp.lower) <= tol) | (np.abs(Ax - qp.upper) <= tol)
        names: list[str] = []
        if hit[0]:
            names.append("clf")
        k = barriers.count
        for i in np.flatnonzero(hit[1 : 1 + k]):
            kind = "obstacle" if barriers.kind[i] == OBSTACLE else "wall"
            names.append(f"{kind}[{barriers.index[i]}]")
        if hit[1 + k] or hit[2 + k]:
            names.append("tilt")
        if abs(result.x[1] - qp.ub[1]) <= 1e-6 * (1 + abs(qp.ub[1])):
            names.append("thrust")
        return tuple(names)
