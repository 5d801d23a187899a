"""The same hierarchical controller written the way most users write it: vectorised NumPy
for the certificates and two cvxpy problems with Parameters, compiled once (DPP) and
re-solved at every call.

It is an implementation of its own, written from the maths (``docs/performance.md``), not
a wrapper of the kernels: the benchmark's baseline and a check of their answers. It solves
the same QPs as :class:`quadcbf.controllers.HierarchicalController` with the default
settings (hard time-varying disc and wall barriers, a linear CLF slack, the projection
mapping, the attitude layer's barrier rows and tilt barrier) wherever no barrier row has
to give; where rows give, it relaxes them as the paper does (one shared slack per layer),
which is ``relaxation: uniform``, not the default per-row prioritised relaxation, so the
bench checks its answers against a controller with ``relaxation: uniform``
(``bench.suite.paper_relaxation``). Constraint selection is left out, since it never
changes the answer. It is not meant for flying.

Position QP, decision ``(a, δ)``::

    minimise |a|² + p δ   s.t.  Lᵀa - δ <= c_V + Lᵀa_ref,  G a >= c,
                                ±a_y - tan φ_max a_z <= tan φ_max g,
                                -g <= a_z <= (2F_max/m) cos φ_max - g,  δ >= 0

with the Riccati CLF of the double integrator, ``V = p₁|e|² + 2p₂eᵀė + p₃|ė|²``,
``L = 2(p₂e + p₃ė)``, ``c_V = -γV - 2ėᵀ(p₁e + p₂ė)`` (``e = p - p_ref``) and the rows of
``ḧ + βḣ + αh >= 0``: disc ``h = |d|² - R²`` gives ``G = 2d``,
``c = 2dᵀö - 2|w|² - βḣ - αh`` (``d = p - o``, ``w = v - ȯ``); wall ``h = nᵀp - e - r``
gives ``G = n``, ``c = -βnᵀv - αh``.

Mapping: ``f = a + g e_z``, ``φ_d = atan2(-f_y, f_z)``, ``u1d = m max(fᵀb(φ), 0)`` with
``b(φ) = (-sin φ, cos φ)``.

Attitude QP, decision ``(u1, μ, δ_V, δ_B)`` with ``u2 = l μ``::

    minimise (u1 - u1d)² + w μ² + λ_V δ_V + λ_B δ_B
    s.t. L_o (l/I) μ - δ_V <= c_Vo                     roll CLF, e = wrap(φ - φ_d)
         (G b(φ)/m) u1 + δ_B >= c + g G_z              the barrier rows on the thrust
         -2φ (l/I) μ + δ_B >= 2ω² + 2βφω - α(φ_max² - φ²)   tilt barrier
         0 <= u1 ∓ μ <= 2F_max,  0 <= u1 <= 2F_max,  δ_V, δ_B >= 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.certificates import care_double_integrator
from quadcbf.errors import QuadcbfError
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Shape
from quadcbf.settings import ControllerSettings
from quadcbf.settings import VehicleParams
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]

#: cvxpy statuses whose answer is taken.
SOLVED = ("optimal", "optimal_inaccurate")


def disc_rows(
    p: Array, v: Array, table: Array, inflation: float, alpha: float, beta: float
) -> tuple[Array, Array, Array]:
    """``(G, c, h)`` of the time-varying disc barriers of an obstacle table (N rows)."""
    o = table[:, Obstacle.CENTRE_Y : Obstacle.CENTRE_Y + 2]
    od = table[:, Obstacle.VELOCITY_Y : Obstacle.VELOCITY_Y + 2]
    odd = table[:, Obstacle.ACCEL_Y : Obstacle.ACCEL_Y + 2]
    R = table[:, Obstacle.SIZE_A] + inflation
    d = p - o
    w = v - od
    h = np.einsum("ij,ij->i", d, d) - R * R
    hdot = 2.0 * np.einsum("ij,ij->i", d, w)
    c = 2.0 * np.einsum("ij,ij->i", d, odd) - 2.0 * np.einsum("ij,ij->i", w, w)
    return 2.0 * d, c - beta * hdot - alpha * h, h


def wall_rows(
    p: Array, v: Array, arena: Arena, inflation: float, alpha: float, beta: float
) -> tuple[Array, Array, Array]:
    """``(G, c, h)`` of the four arena sides (left, right, ground, ceiling)."""
    normals, offsets = arena.half_planes()
    h = normals @ p - offsets - inflation
    return normals, -beta * (normals @ v) - alpha * h, h


def barrier_rows(
    state: Array,
    snapshot: ObstacleSnapshot,
    arena: Arena | None,
    inflation: float,
    alpha: float,
    beta: float,
) -> tuple[Array, Array]:
    """``(G, c)`` of every disc barrier, then the walls of ``arena`` (if any), at ``state``."""
    p = np.array([state[0], state[2]])
    v = np.array([state[1], state[3]])
    G, c, _ = disc_rows(p, v, snapshot.table, inflation, alpha, beta)
    if arena is None:
        return G, c
    Gw, cw, _ = wall_rows(p, v, arena, inflation, alpha, beta)
    return np.vstack([G, Gw]), np.concatenate([c, cw])


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to ``(-π, π]``."""
    return math.atan2(math.sin(angle), math.cos(angle))


@dataclass(frozen=True)
class BaselineAnswer:
    """One call's answer: the virtual acceleration ``a`` (position layer), the input
    ``u = (u1, u2)`` (attitude layer), NaN where the layer did not run or its QP failed;
    ``failed`` names the failed layer (``""``: none) and its cvxpy status."""

    a: Array
    u: Array
    failed: str = ""

    @property
    def ok(self) -> bool:
        """Whether every QP the call asked for was solved."""
        return not self.failed


_NAN2 = np.full(2, math.nan)


class CvxpyHierarchicalController:
    """Position QP → mapping → attitude QP with cvxpy, for a fixed obstacle count (module
    docstring). A failed solve is returned as a :class:`BaselineAnswer` with ``failed`` set,
    never raised."""

    def __init__(
        self,
        settings: ControllerSettings,
        vehicle: VehicleParams,
        reference: Any,
        arena: Arena | None,
        n_obstacles: int,
        solver: str = "CLARABEL",
    ) -> None:
        try:
            import cvxpy as cp
        except ImportError as exc:  # pragma: no cover - optional
            raise QuadcbfError("bench: the cvxpy baseline needs the cvxpy package") from exc
        ps, ats = settings.position, settings.attitude
        if (
            ps.cbf_slack != "none"
            or ps.clf_slack != "linear"
            or ps.obstacle_barrier != "time_varying"
            or not ats.obstacle_barrier
            or not ats.tilt_barrier
            or settings.thrust_mapping != "projection"
        ):
            raise QuadcbfError("bench: the cvxpy baseline covers the default settings only")
        self.solver = solver
        self.vehicle = vehicle
        self.reference = reference
        self.arena = arena if ps.wall_barrier else None
        self.inflation = vehicle.collision_radius + ps.safety_margin
        self.alpha, self.beta = ps.cbf.alpha, ps.cbf.beta
        self.clf_p = care_double_integrator(ps.clf.q_pos, ps.clf.q_vel, ps.clf.r)
        self.gamma_p = ps.clf.gamma
        self.clf_o = care_double_integrator(ats.clf.q_pos, ats.clf.q_vel, ats.clf.r)
        self.gamma_o = ats.clf.gamma
        self.tilt = (ats.max_tilt, ats.tilt_cbf.alpha, ats.tilt_cbf.beta)
        self.gain = vehicle.arm_length / vehicle.inertia
        self.n = n_obstacles + (4 if self.arena is not None else 0)
        g = vehicle.gravity
        tan_t = math.tan(ps.max_tilt)
        two_f = 2.0 * vehicle.max_rotor_force
        az_max = two_f / vehicle.mass * math.cos(ps.max_tilt) - g
        # position problem
        a = cp.Variable(2)
        d = cp.Variable(nonneg=True)
        self.L = cp.Parameter(2)
        self.cV = cp.Parameter()
        self.G = cp.Parameter((self.n, 2))
        self.c = cp.Parameter(self.n)
        cons = [
            self.L @ a - d <= self.cV,
            self.G @ a >= self.c,
            a[1] >= -g,
            a[0] - tan_t * a[1] <= tan_t * g,
            -a[0] - tan_t * a[1] <= tan_t * g,
        ]
        if math.isfinite(az_max):
            cons.append(a[1] <= az_max)
        self.a = a
        self.pos = cp.Problem(cp.Minimize(cp.sum_squares(a) + ps.clf_slack_weight * d), cons)
        # attitude problem
        u1 = cp.Variable()
        mu = cp.Variable()
        dl = cp.Variable(nonneg=True)
        db = cp.Variable(nonneg=True)
        self.u1d = cp.Parameter()
        self.Lmu = cp.Parameter()
        self.cVo = cp.Parameter()
        self.Gb = cp.Parameter(self.n)
        self.cb = cp.Parameter(self.n)
        self.gt = cp.Parameter()
        self.ct = cp.Parameter()
        acons = [
            self.Lmu * mu - dl <= self.cVo,
            self.Gb * u1 + db >= self.cb,
            self.gt * mu + db >= self.ct,
            u1 - mu >= 0,
            u1 + mu >= 0,
            u1 >= 0,
        ]
        if math.isfinite(two_f):
            acons += [u1 - mu <= two_f, u1 + mu <= two_f, u1 <= two_f]
        self.u1, self.mu = u1, mu
        self.att = cp.Problem(
            cp.Minimize(
                cp.square(u1 - self.u1d)
                + ats.moment_weight * cp.square(mu)
                + ats.clf_slack_weight * dl
                + ats.cbf_slack_weight * db
            ),
            acons,
        )
        # compile once (cvxpy's DPP canonicalisation is cached on the problems)
        self._dummy_fill()
        self._solve(self.pos)
        self._solve(self.att)

    def _dummy_fill(self) -> None:
        self.L.value = np.ones(2)
        self.cV.value = 0.0
        self.G.value = np.ones((self.n, 2))
        self.c.value = -np.ones(self.n)
        self.u1d.value = 1.0
        self.Lmu.value = 1.0
        self.cVo.value = 0.0
        self.Gb.value = np.ones(self.n)
        self.cb.value = -np.ones(self.n)
        self.gt.value = 0.0
        self.ct.value = -1.0

    def _solve(self, problem: Any) -> str:
        """Solve ``problem``; returns ``""`` or why it failed."""
        try:
            problem.solve(solver=self.solver)
        except Exception as exc:  # cvxpy's SolverError and the solvers' own
            return f"{type(exc).__name__}: {exc}"
        return "" if problem.status in SOLVED else str(problem.status)

    def rows(self, state: Array, snapshot: ObstacleSnapshot) -> tuple[Array, Array]:
        """The barrier rows ``G a >= c`` at ``state`` (obstacles, then walls)."""
        if snapshot.count and np.any(snapshot.table[:, Obstacle.SHAPE] != Shape.DISC):
            raise QuadcbfError("bench: the cvxpy baseline covers disc obstacles only")
        return barrier_rows(state, snapshot, self.arena, self.inflation, self.alpha, self.beta)

    def _position_qp(self, t: float, state: Array, G: Array, c: Array) -> tuple[Array, str]:
        p = np.array([state[0], state[2]])
        vel = np.array([state[1], state[3]])
        p_ref, v_ref, a_ref = self.reference.state(t)
        e = p - np.asarray(p_ref)
        ed = vel - np.asarray(v_ref)
        p1, p2, p3 = self.clf_p
        V = p1 * (e @ e) + 2.0 * p2 * (e @ ed) + p3 * (ed @ ed)
        L = 2.0 * (p2 * e + p3 * ed)
        self.L.value = L
        self.cV.value = -self.gamma_p * V - 2.0 * float(ed @ (p1 * e + p2 * ed)) + float(
            L @ np.asarray(a_ref)
        )
        self.G.value = G
        self.c.value = c
        failed = self._solve(self.pos)
        if failed or self.a.value is None:
            return _NAN2, failed or "no answer"
        return np.asarray(self.a.value, dtype=float).reshape(2), ""

    def mapping(self, a: Array, phi: float) -> tuple[float, float]:
        """``(u1d, φ_d)`` of the virtual acceleration ``a`` at roll ``phi``."""
        v = self.vehicle
        fy, fz = float(a[0]), float(a[1]) + v.gravity
        return v.mass * max(-fy * math.sin(phi) + fz * math.cos(phi), 0.0), math.atan2(-fy, fz)

    def _attitude_qp(self, state: Array, G: Array, c: Array, a: Array) -> tuple[Array, str]:
        if not np.all(np.isfinite(a)):
            return _NAN2, "no virtual acceleration to map"
        v = self.vehicle
        phi, omega = float(state[4]), float(state[5])
        u1d, phi_d = self.mapping(a, phi)
        e = wrap_angle(phi - phi_d)
        p1, p2, p3 = self.clf_o
        V = p1 * e * e + 2.0 * p2 * e * omega + p3 * omega * omega
        max_tilt, t_alpha, t_beta = self.tilt
        b = np.array([-math.sin(phi), math.cos(phi)])
        self.u1d.value = u1d
        self.Lmu.value = 2.0 * (p2 * e + p3 * omega) * self.gain
        self.cVo.value = -self.gamma_o * V - 2.0 * omega * (p1 * e + p2 * omega)
        self.Gb.value = G @ b / v.mass
        self.cb.value = c + v.gravity * G[:, 1]
        self.gt.value = -2.0 * phi * self.gain
        h_tilt = max_tilt * max_tilt - phi * phi
        self.ct.value = 2.0 * omega * omega + t_beta * 2.0 * phi * omega - t_alpha * h_tilt
        failed = self._solve(self.att)
        u1, mu = self.u1.value, self.mu.value
        if failed or u1 is None or mu is None:
            return _NAN2, failed or "no answer"
        return np.array([float(u1), float(mu) * v.arm_length]), ""

    def position(self, t: float, state: Array, snapshot: ObstacleSnapshot) -> BaselineAnswer:
        """The position layer: rows, position QP and mapping."""
        G, c = self.rows(state, snapshot)
        a, failed = self._position_qp(t, state, G, c)
        if not failed:
            self.mapping(a, float(state[4]))
        return BaselineAnswer(a, _NAN2, f"position: {failed}" if failed else "")

    def attitude(
        self, t: float, state: Array, snapshot: ObstacleSnapshot, a: Array
    ) -> BaselineAnswer:
        """The attitude layer on the held virtual acceleration ``a``: rows, mapping and
        attitude QP."""
        G, c = self.rows(state, snapshot)
        u, failed = self._attitude_qp(state, G, c, np.asarray(a, dtype=float))
        held = np.asarray(a, dtype=float)
        return BaselineAnswer(held, u, f"attitude: {failed}" if failed else "")

    def full(self, t: float, state: Array, snapshot: ObstacleSnapshot) -> BaselineAnswer:
        """Both layers: rows, position QP, mapping and attitude QP. A failed position QP
        ends the call (there is no acceleration to map)."""
        G, c = self.rows(state, snapshot)
        a, failed = self._position_qp(t, state, G, c)
        if failed:
            return BaselineAnswer(a, _NAN2, f"position: {failed}")
        u, failed = self._attitude_qp(state, G, c, a)
        return BaselineAnswer(a, u, f"attitude: {failed}" if failed else "")

    def step(self, t: float, state: Array, obstacles: ObstacleSnapshot) -> Array:
        """``u = (u1, u2)`` of a full step (NaN if a QP failed)."""
        return self.full(t, state, obstacles).u
