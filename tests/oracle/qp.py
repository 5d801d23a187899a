"""The readable NumPy reference of both layers' QPs (test oracle).

Taken from the ``build_qp`` methods of the v0.1 ``PositionController`` and
``AttitudeController`` (``git show 04771bb:src/quadcbf/controllers/position.py`` and
``.../attitude.py``), built on the NumPy certificates of :mod:`oracle.cbf` and
:mod:`oracle.clf`; the compiled kernels (:mod:`quadcbf.kernels.position`,
:mod:`quadcbf.kernels.attitude`) are held to these QPs row for row.

Position layer, decision ``x = (a_y, a_z, δ[, δ_cbf])``:

    minimise   |a|² + p δ            (or p δ² with a quadratic slack)  [+ λ δ_cbf]
    subject to Lᵀa - δ <= c_V + Lᵀa_ref               CLF  V̇_p + γV_p <= δ
               G_j a [+ δ | + δ_cbf] >= c_j           obstacle and wall HOCBFs
               ±a_y - tan(φ_max) a_z <= tan(φ_max) g  tilt bound
               -g <= a_z <= (u1_max/m) cos(φ_max) - g thrust bounds
               δ, δ_cbf >= 0.

Attitude layer, decision ``x = (u1, μ, δ_CLF, δ_CBF)`` with ``μ = u2 / l``:

    minimise   (u1 - u1d)² + w μ² + λ_CLF δ_CLF + λ_CBF δ_CBF
    subject to L (l/Ixx) μ - δ_CLF <= c_V          roll CLF
               (G_j b(φ)/m) u1 + δ_CBF >= c_j + g G_j,z
               (-2φ)(l/Ixx) μ + δ_CBF >= c_tilt     tilt barrier
               0 <= u1 ∓ μ <= 2 F_max               rotor limits
               0 <= u1 <= 2 F_max,  δ_CLF, δ_CBF >= 0.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from oracle.cbf import BarrierRows
from oracle.cbf import obstacle_barriers
from oracle.cbf import stack_barriers
from oracle.cbf import tilt_barrier
from oracle.cbf import wall_barriers
from oracle.clf import RiccatiCLF
from quadcbf.qp import QP
from quadcbf.settings import AttitudeSettings
from quadcbf.settings import PositionSettings
from quadcbf.settings import VehicleParams
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]
INF = math.inf
ReferenceState = tuple[Array, Array, Array]


def wrap_angle(x: float) -> float:
    """``x`` wrapped to ``(-π, π]``."""
    return math.atan2(math.sin(x), math.cos(x))


def thrust_axis(phi: float) -> Array:
    """``b(φ) = [-sin φ, cos φ]``: the direction of thrust in the (y, z) plane."""
    return np.array([-math.sin(phi), math.cos(phi)])


def virtual_to_physical(
    a: Array, phi: float, mass: float, gravity: float, mode: str = "projection"
) -> tuple[float, float]:
    """``(u1d, φ_d)`` that realise the virtual acceleration ``a`` (paper eqs. 7-9)."""
    fy = float(a[0])
    fz = float(a[1]) + gravity
    phi_d = math.atan2(-fy, fz)
    if mode == "norm":
        u1d = mass * math.hypot(fy, fz)
    else:
        u1d = mass * max(-fy * math.sin(phi) + fz * math.cos(phi), 0.0)
    return u1d, phi_d


def reference_state(
    goal: Array, start: Array | None = None, speed: float = 1.0, t: float = 0.0
) -> ReferenceState:
    """``(p_ref, v_ref, a_ref)`` at ``t`` of the set-point ``goal`` (``start`` None) or of
    the line ``start → goal`` with the minimum-jerk law ``s = 10τ³ - 15τ⁴ + 6τ⁵``,
    ``τ = t/T``, ``T = 1.875 |goal - start| / speed`` (the v0.1 references)."""
    goal = np.asarray(goal, dtype=float)
    z = np.zeros(2)
    if start is None:
        return goal, z, z
    start = np.asarray(start, dtype=float)
    delta = goal - start
    T = max(1.875 * float(np.linalg.norm(delta)) / speed, 1e-9)
    tau = min(max(t / T, 0.0), 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    if t >= T or t <= 0:
        ds = dds = 0.0
    else:
        ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T
        dds = (60 * tau - 180 * tau**2 + 120 * tau**3) / T**2
    return start + s * delta, ds * delta, dds * delta


class PositionQP:
    """The position layer's barrier rows and QP, in NumPy."""

    def __init__(
        self, settings: PositionSettings, vehicle: VehicleParams, arena: Arena | None = None
    ) -> None:
        self.settings = settings
        self.vehicle = vehicle
        self.arena = arena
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

    def build_qp(
        self,
        reference: ReferenceState,
        state: Array,
        barriers: BarrierRows,
        cbf_slack_weight: float | None,
    ) -> tuple[QP, float]:
        """The QP of the module docstring; returns it and ``V_p``. ``cbf_slack_weight``
        adds a separate barrier slack of that weight."""
        s = self.settings
        p = np.array([state[0], state[2]])
        v = np.array([state[1], state[3]])
        p_ref, v_ref, a_ref = reference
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


class AttitudeQP:
    """The attitude layer's QP, in NumPy."""

    def __init__(self, settings: AttitudeSettings, vehicle: VehicleParams) -> None:
        self.settings = settings
        self.vehicle = vehicle
        self.clf = RiccatiCLF(settings.clf)
        self.m = vehicle.mass
        self.g = vehicle.gravity
        self.l = vehicle.arm_length
        self.gain = vehicle.arm_length / vehicle.inertia  # φ̈ per newton of μ
        self.two_fmax = 2.0 * vehicle.max_rotor_force

    def build_qp(
        self, state: Array, u1d: float, phi_d: float, barriers: BarrierRows | None
    ) -> tuple[QP, float]:
        """The QP of the module docstring; returns it and ``V_o``."""
        s = self.settings
        phi, omega = float(state[4]), float(state[5])
        e = np.array([wrap_angle(phi - phi_d)])
        edot = np.array([omega])
        clf = self.clf.constraint(e, edot)
        use_obs = barriers is not None and s.obstacle_barrier and barriers.count > 0
        k = barriers.count if (use_obs and barriers is not None) else 0
        m_rows = 1 + k + (1 if s.tilt_barrier else 0) + 2
        H = np.diag([2.0, 2.0 * s.moment_weight, 0.0, 0.0])
        f = np.array([-2.0 * u1d, 0.0, s.clf_slack_weight, s.cbf_slack_weight])
        A = np.zeros((m_rows, 4))
        lower = np.full(m_rows, -INF)
        upper = np.full(m_rows, INF)
        A[0, 1] = float(clf.L[0]) * self.gain
        A[0, 2] = -1.0
        upper[0] = clf.c
        r = 1
        if k and barriers is not None:
            b = thrust_axis(phi)
            A[r : r + k, 0] = (barriers.G @ b) / self.m
            A[r : r + k, 3] = 1.0
            lower[r : r + k] = barriers.c + self.g * barriers.G[:, 1]
            r += k
        if s.tilt_barrier:
            tb = tilt_barrier(phi, omega, s.max_tilt, s.tilt_cbf.alpha, s.tilt_cbf.beta)
            A[r, 1] = tb.g * self.gain
            A[r, 3] = 1.0
            lower[r] = tb.c
            r += 1
        A[r, :2] = (1.0, -1.0)
        A[r + 1, :2] = (1.0, 1.0)
        lower[r : r + 2] = 0.0
        upper[r : r + 2] = self.two_fmax
        lb = np.array([0.0, -INF, 0.0, 0.0])
        ub = np.array([self.two_fmax, INF, INF, INF])
        return QP(H, f, A, lower, upper, lb, ub), clf.V
