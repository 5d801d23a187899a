"""Orientation-level CLF-CBF-QP (paper eqs. 10-12, DESIGN §1).

Decision ``x = (u1, μ, δ_CLF, δ_CBF)`` with ``μ = u2 / l`` the rotor force difference
``F_r - F_l`` (so both inputs are in newtons):

    minimise   (u1 - u1d)² + w μ² + λ_CLF δ_CLF + λ_CBF δ_CBF
    subject to L (l/Ixx) μ - δ_CLF <= c_V          roll CLF  V̇_o + γ_o V_o <= δ_CLF
               (G_j b(φ)/m) u1 + δ_CBF >= c_j + g G_j,z
                                                   position barriers on the real thrust
               (-2φ)(l/Ixx) μ + δ_CBF >= c_tilt     tilt barrier  h = φ_max² - φ²
               0 <= u1 ∓ μ <= 2 F_max               rotor limits  0 <= F_l, F_r <= F_max
               0 <= u1 <= 2 F_max,  δ_CLF, δ_CBF >= 0.

The roll error is ``e = φ - φ_d`` (wrapped to (-π, π]), ``ė = φ̇``: the desired roll is held
between position updates, so ``φ̇_d = φ̈_d = 0``. The barrier rows are those of the position
layer at the current state (same ``α, β``), with ``a = -g e_z + (u1/m) b(φ)`` substituted.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from quadcbf.certificates import BarrierRows, RiccatiCLF, tilt_barrier
from quadcbf.controllers import assembly as kernels
from quadcbf.controllers.diagnostics import Fallback, LayerDiagnostics
from quadcbf.controllers.mapping import thrust_axis
from quadcbf.controllers.workspace import BarrierBuffers, QPBuffers
from quadcbf.qp import QP, QPStatus
from quadcbf.settings import AttitudeSettings, VehicleParams

Array = NDArray[np.float64]
INF = math.inf
MAX_RESOLVES = 8
_EMPTY = BarrierBuffers(1)
_EMPTY.count = 0


def wrap_angle(x: float) -> float:
    """``x`` wrapped to ``(-π, π]``."""
    return math.atan2(math.sin(x), math.cos(x))


class AttitudeController:
    """Tracks ``(u1d, φ_d)`` with the real inputs ``(u1, u2)``."""

    def __init__(
        self, settings: AttitudeSettings, vehicle: VehicleParams, solver: str = "daqp"
    ) -> None:
        self.settings = settings
        self.vehicle = vehicle
        self.solver = solver
        self.clf = RiccatiCLF(settings.clf)
        self.m = vehicle.mass
        self.g = vehicle.gravity
        self.l = vehicle.arm_length
        self.gain = vehicle.arm_length / vehicle.inertia  # φ̈ per newton of μ
        self.two_fmax = 2.0 * vehicle.max_rotor_force
        self._qp = QPBuffers(4, 24)
        c = self.clf
        self._params = np.array(
            [
                c.p11,
                c.p12,
                c.p22,
                c.gamma,
                settings.max_tilt,
                settings.tilt_cbf.alpha,
                settings.tilt_cbf.beta,
                self.m,
                self.g,
                self.gain,
                self.two_fmax,
                settings.moment_weight,
                settings.clf_slack_weight,
                settings.cbf_slack_weight,
            ]
        )

    def build_qp(
        self, state: Array, u1d: float, phi_d: float, barriers: BarrierRows | None
    ) -> tuple[QP, float]:
        """The QP of the module docstring from the NumPy certificates (the reference the
        compiled kernel is tested against); returns it and ``V_o``."""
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

    def solve(
        self, state: Array, u1d: float, phi_d: float, rows: BarrierBuffers | None
    ) -> tuple[Array, LayerDiagnostics]:
        """The input ``(u1, u2)`` and the layer's diagnostics.

        ``rows`` are the position layer's barrier rows at this state with ``rows.keep``
        marking those selected (``None``: no obstacle barriers). Every constraint but the
        rotor limits is soft, so the QP is always feasible in exact arithmetic; a failed
        solve falls back to a roll PD law (reported, see :class:`Fallback`).
        """
        s = self.settings
        use = rows is not None and s.obstacle_barrier
        r = rows if (use and rows is not None) else _EMPTY
        diag = LayerDiagnostics(rows_total=r.count)
        first = True
        phi = float(state[4])
        while True:
            qp = self._qp
            if r.count + 4 > qp.capacity:
                qp = self._qp = qp.ensure(r.count + 4)
            m, V, h_tilt = kernels.attitude_qp(
                state,
                phi_d,
                u1d,
                self._params,
                r.count,
                r.G,
                r.c,
                r.keep,
                use,
                s.tilt_barrier,
                qp.H,
                qp.f,
                qp.A,
                qp.bu,
                qp.bl,
            )
            x, status, elapsed, _lam = qp.solve(m, self.solver)
            diag.solve_time += elapsed
            if first:
                diag.status, diag.V, diag.tilt_h = status, V, h_tilt
                first = False
            if status != QPStatus.OPTIMAL:
                diag.fallback = Fallback.EMERGENCY
                return self._pd(state, u1d, phi_d), diag
            if (
                use
                and diag.resolves < MAX_RESOLVES
                and kernels.attitude_violated_rows(
                    r.count, r.G, r.c, r.keep, phi, self.m, self.g, x[0], x[3], 1e-9
                )
            ):
                diag.resolves += 1
                continue
            break
        diag.rows_in_qp = m - 3 - (1 if s.tilt_barrier else 0)
        diag.clf_slack = max(float(x[2]), 0.0)
        diag.cbf_slack = max(float(x[3]), 0.0)
        return np.array([float(x[0]), float(x[1]) * self.l]), diag

    def _pd(self, state: Array, u1d: float, phi_d: float) -> Array:
        """Roll PD law with the CLF's LQR gains: ``φ̈ = -(p₁₂ e + p₂₂ ė)/r``."""
        e = wrap_angle(float(state[4]) - phi_d)
        acc = -(self.clf.p12 * e + self.clf.p22 * float(state[5])) / self.settings.clf.r
        u2 = acc * self.vehicle.inertia
        u1 = min(max(u1d, 0.0), self.two_fmax)
        return np.array([u1, u2])
