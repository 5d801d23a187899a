"""Position-level CLF-CBF-QP (paper eqs. 4-6 and 18-19, DESIGN §1).

Decision ``x = (a_y, a_z, δ[, δ_cbf])``, the virtual acceleration and slacks:

    minimise   |a|² + p δ            (or p δ² with a quadratic slack)  [+ λ δ_cbf]
    subject to Lᵀa - δ <= c_V + Lᵀa_ref               CLF  V̇_p + γV_p <= δ
               G_j a [+ δ | + δ_cbf] >= c_j           obstacle and wall HOCBFs
               ±a_y - tan(φ_max) a_z <= tan(φ_max) g  tilt bound
               -g <= a_z <= (u1_max/m) cos(φ_max) - g thrust bounds (inner polytope of
                                                      |a + g e_z| <= u1_max/m)
               δ, δ_cbf >= 0.

The hot path (:meth:`PositionController.solve`) assembles this with the compiled kernels of
:mod:`quadcbf.controllers.assembly`; :meth:`PositionController.build_qp` builds the same QP
from the NumPy certificates and is the reference the tests hold the kernels to.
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
from quadcbf.controllers import assembly as kernels
from quadcbf.controllers.diagnostics import Fallback, LayerDiagnostics
from quadcbf.controllers.reference import Reference
from quadcbf.controllers.workspace import BarrierBuffers, QPBuffers
from quadcbf.qp import QP, QPStatus
from quadcbf.settings import PositionSettings, VehicleParams
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]
INF = math.inf
BRAKE_GAIN = 2.0
MAX_RESOLVES = 8
ACCEL_MARGIN = 2.0  # m/s², added to the last answer's |a| by constraint selection
_MODES = {"none": 0, "time_varying": 1, "time_invariant": 2}
_CBF_SLACK = {"none": 0, "shared": 1, "separate": 2}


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
        # the largest |a| the tilt and thrust bounds admit (4 g when thrust is unlimited)
        if math.isfinite(self.az_max):
            top = self.az_max + self.g
            self.accel_bound = max(math.hypot(self.tan_tilt * top, self.az_max), self.g)
        else:
            self.accel_bound = 4.0 * self.g
        self._mode = _MODES[settings.obstacle_barrier]
        self._walls = (
            np.array([arena.y_min, arena.y_max, arena.z_min, arena.z_max])
            if arena is not None
            else np.zeros(4)
        )
        self.rows = BarrierBuffers(16)
        self._qp3 = QPBuffers(3, 24)
        self._qp4 = QPBuffers(4, 24)
        self._n_obs = 0
        self._pack()

    # -- the readable reference -------------------------------------------------------
    def barriers(self, p: Array, v: Array, obstacles: ObstacleSnapshot) -> BarrierRows:
        """The barrier rows ``G a >= c`` of every obstacle and wall, as configured."""
        s = self.settings
        parts = []
        if s.obstacle_barrier != "none":
            parts.append(
                obstacle_barriers(
                    p,
                    v,
                    obstacles,
                    self.inflation,
                    s.cbf.alpha,
                    s.cbf.beta,
                    time_varying=s.obstacle_barrier == "time_varying",
                )
            )
        if s.wall_barrier and self.arena is not None:
            parts.append(wall_barriers(p, v, self.arena, self.inflation, s.cbf.alpha, s.cbf.beta))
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
        """The QP of the module docstring from the NumPy certificates; returns it and
        ``V_p``. ``cbf_slack_weight`` adds a separate barrier slack of that weight."""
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

    # -- the hot path -----------------------------------------------------------------
    def _pack(self) -> None:
        s = self.settings
        clf = self.clf
        self._row_params = np.array(
            [
                self.inflation,
                s.cbf.alpha,
                s.cbf.beta,
                s.selection_horizon,
                self.accel_bound,
                *self._walls,
                self.accel_bound,  # guess of |a|, updated after each solve
            ]
        )
        self._qp_params = np.array(
            [
                clf.p11,
                clf.p12,
                clf.p22,
                clf.gamma,
                self.tan_tilt,
                self.g,
                self.az_max,
                s.clf_slack_weight,
            ]
        )
        self._use_walls = s.wall_barrier and self.arena is not None
        self._linear = s.clf_slack == "linear"
        self._slack_mode = _CBF_SLACK[s.cbf_slack]

    def reset(self) -> None:
        """Forget the last answer (constraint selection's guess of its size)."""
        self._row_params[9] = self.accel_bound

    def fill_rows(self, state: Array, obstacles: ObstacleSnapshot) -> BarrierBuffers:
        """Compute every barrier row at ``state`` into the reused buffers, and mark the
        rows that constraint selection lets into the QP."""
        n_obs = obstacles.count if self._mode else 0
        rows = self.rows
        if n_obs + 4 > rows.capacity:
            rows = self.rows = rows.ensure(n_obs + 4)
        rows.count = kernels.barrier_rows(
            state,
            obstacles.position,
            obstacles.velocity,
            obstacles.acceleration,
            obstacles.radius,
            self._row_params,
            self._mode,
            self._use_walls,
            self.settings.selection,
            rows.G,
            rows.c,
            rows.h,
            rows.keep,
        )
        self._n_obs = n_obs
        return rows

    def solve(
        self,
        t: float,
        state: Array,
        obstacles: ObstacleSnapshot,
        rows: BarrierBuffers | None = None,
    ) -> tuple[Array, LayerDiagnostics]:
        """The virtual acceleration and the layer's diagnostics.

        ``rows`` may be passed if :meth:`fill_rows` was already called at this state. If
        the configured QP is not solved, the fallbacks of :class:`Fallback` follow, each
        reported in the diagnostics (never a silent nominal input).
        """
        if rows is None:
            rows = self.fill_rows(state, obstacles)
        p_ref, v_ref, a_ref = self.reference.state(t)
        mode = self._slack_mode
        weight = self.settings.cbf_slack_weight
        selection = self.settings.selection
        diag = LayerDiagnostics(rows_total=rows.count)
        first = True
        while True:
            qp = self._qp4 if mode == 2 else self._qp3
            if rows.count + 3 > qp.capacity:
                qp = qp.ensure(rows.count + 3)
                if mode == 2:
                    self._qp4 = qp
                else:
                    self._qp3 = qp
            m, V = kernels.position_qp(
                state,
                p_ref,
                v_ref,
                a_ref,
                self._qp_params,
                self._linear,
                mode,
                weight,
                rows.count,
                rows.G,
                rows.c,
                rows.keep,
                qp.H,
                qp.f,
                qp.A,
                qp.bu,
                qp.bl,
                qp.rows,
            )
            x, status, elapsed, lam = qp.solve(m, self.solver)
            diag.solve_time += elapsed
            if first:
                diag.status, diag.V = status, V
                first = False
            if status == QPStatus.OPTIMAL:
                if (
                    selection
                    and diag.resolves < MAX_RESOLVES
                    and kernels.violated_rows(
                        rows.count, rows.G, rows.c, rows.keep, x[0], x[1], 1e-9
                    )
                ):
                    diag.resolves += 1
                    continue
                break
            if diag.fallback == Fallback.RELAXED:
                diag.fallback = Fallback.EMERGENCY
                return self._brake(state), diag
            # relax: every barrier row gets a separate slack of the fallback weight
            diag.fallback = Fallback.RELAXED
            mode, weight = 2, self.settings.fallback_cbf_weight
            rows.keep[: rows.count] = True
        diag.rows_in_qp = m - 3
        # the next selection guesses the answer's size from this one (+ a margin)
        self._row_params[9] = min(math.hypot(x[0], x[1]) + ACCEL_MARGIN, self.accel_bound)
        diag.clf_slack = max(float(x[2]), 0.0)
        if qp.n == 4:
            diag.cbf_slack = max(float(x[3]), 0.0)
        elif mode == 1:
            # the shared δ relaxes the barrier rows by what they are short of without it
            kept = rows.keep[: rows.count]
            short = rows.c[: rows.count][kept] - rows.G[: rows.count][kept] @ x[:2]
            diag.cbf_slack = max(float(short.max()), 0.0) if short.size else 0.0
        if lam is None:  # a backend without multipliers: find the tight rows
            lam = self._tight(qp, m, x)
        diag.x, diag.duals, diag.row_map = x, lam, qp.rows[: m - 3].copy()
        diag.n_obstacles = self._n_obs
        return x[:2].copy(), diag

    def _brake(self, state: Array) -> Array:
        a = -BRAKE_GAIN * np.array([state[1], state[3]], dtype=float)
        a[1] = min(max(a[1], -self.g), self.az_max)
        lim = self.tan_tilt * (a[1] + self.g)
        a[0] = min(max(a[0], -lim), lim)
        return a

    @staticmethod
    def _tight(qp: QPBuffers, m: int, x: Array) -> Array:
        """Stand-in multipliers (1 where tight) for backends that return none."""
        out = np.zeros(qp.n + m)
        idx = np.zeros(m, dtype=np.int64)
        count = kernels.active_rows(qp.n, m, qp.A, x, qp.bl, qp.bu, 1e-6, idx)
        out[qp.n + idx[:count]] = 1.0
        if abs(x[1] - qp.bu[1]) <= 1e-6 * (1 + abs(qp.bu[1])):
            out[1] = 1.0
        return out
