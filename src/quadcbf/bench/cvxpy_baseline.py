"""The same hierarchical controller written the way most users write it: NumPy
certificates and two cvxpy problems with Parameters, compiled once (DPP) and re-solved.

It solves the same QPs as :class:`quadcbf.controllers.HierarchicalController` (no
constraint selection, hard position barriers, linear slacks, the projection mapping) and
is the benchmark's baseline; it is not meant for flying.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.certificates import RiccatiCLF, tilt_barrier
from quadcbf.controllers.attitude import wrap_angle
from quadcbf.controllers.mapping import thrust_axis, virtual_to_physical
from quadcbf.controllers.position import PositionController
from quadcbf.controllers.reference import Reference
from quadcbf.errors import QuadcbfError
from quadcbf.settings import ControllerSettings, VehicleParams
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]


class CvxpyHierarchicalController:
    """Position QP → mapping → attitude QP with cvxpy, for a fixed obstacle count."""

    def __init__(
        self,
        settings: ControllerSettings,
        vehicle: VehicleParams,
        reference: Reference,
        arena: Arena,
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
            or settings.thrust_mapping != "projection"
        ):
            raise QuadcbfError("bench: the cvxpy baseline covers the default settings only")
        self.cp = cp
        self.solver = solver
        self.vehicle = vehicle
        self.reference = reference
        self.settings = settings
        # the readable NumPy certificates of the default path build the rows
        self.rows_of = PositionController(
            ps.model_copy(update={"selection": False}), vehicle, reference, arena
        )
        self.n = n_obstacles + 4
        g = vehicle.gravity
        tan_t = math.tan(ps.max_tilt)
        az_max = self.rows_of.az_max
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
        two_f = 2.0 * vehicle.max_rotor_force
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
        self.clf_p = RiccatiCLF(ps.clf)
        self.clf_o = RiccatiCLF(ats.clf)
        self.gain = vehicle.arm_length / vehicle.inertia
        # compile once
        self._dummy_fill()
        self.pos.solve(solver=solver)
        self.att.solve(solver=solver)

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

    def step(self, t: float, state: Array, obstacles: ObstacleSnapshot) -> Array:
        """Both layers at once (the position layer runs every call); returns ``(u1, u2)``."""
        v = self.vehicle
        p = np.array([state[0], state[2]])
        vel = np.array([state[1], state[3]])
        rows = self.rows_of.barriers(p, vel, obstacles)
        p_ref, v_ref, a_ref = self.reference.state(t)
        clf = self.clf_p.constraint(p - p_ref, vel - v_ref)
        self.L.value = clf.L
        self.cV.value = clf.c + float(clf.L @ a_ref)
        self.G.value = rows.G
        self.c.value = rows.c
        self.pos.solve(solver=self.solver)
        a = np.asarray(self.a.value, dtype=float)
        u1d, phi_d = virtual_to_physical(a, float(state[4]), v.mass, v.gravity)
        phi, omega = float(state[4]), float(state[5])
        co = self.clf_o.constraint(np.array([wrap_angle(phi - phi_d)]), np.array([omega]))
        ats = self.settings.attitude
        tb = tilt_barrier(phi, omega, ats.max_tilt, ats.tilt_cbf.alpha, ats.tilt_cbf.beta)
        b = thrust_axis(phi)
        self.u1d.value = u1d
        self.Lmu.value = float(co.L[0]) * self.gain
        self.cVo.value = co.c
        self.Gb.value = rows.G @ b / v.mass
        self.cb.value = rows.c + v.gravity * rows.G[:, 1]
        self.gt.value = tb.g * self.gain
        self.ct.value = tb.c
        self.att.solve(solver=self.solver)
        u1, mu = self.u1.value, self.mu.value
        if u1 is None or mu is None:
            status = self.att.status
            raise QuadcbfError(f"bench: the cvxpy baseline's attitude QP failed ({status})")
        return np.array([float(u1), float(mu) * v.arm_length])

    @property
    def last_acceleration(self) -> Any:
        """The last position-layer answer ``a``."""
        return self.a.value
