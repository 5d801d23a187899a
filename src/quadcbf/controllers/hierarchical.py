"""The hierarchical controller of paper Fig. 3: position QP → mapping → attitude QP.

``step(t, state, obstacles)`` is called at the attitude rate. The position layer runs when
its period has come (zero-order hold of ``(u1d, φ_d)`` in between); the attitude layer runs
every call. It needs no simulator: any plant that supplies the state and the obstacles can
call it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadcbf.controllers.attitude import AttitudeController
from quadcbf.controllers.diagnostics import LayerDiagnostics
from quadcbf.controllers.mapping import virtual_to_physical
from quadcbf.controllers.position import PositionController
from quadcbf.controllers.reference import Reference
from quadcbf.controllers.workspace import BarrierBuffers
from quadcbf.settings import ControllerSettings, Rates, VehicleParams
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]


@dataclass
class Command:
    """One control step's output: the input ``u = (u1, u2)`` and what produced it."""

    u: Array
    u1d: float
    phi_d: float
    a: Array
    position_updated: bool
    position: LayerDiagnostics
    attitude: LayerDiagnostics
    step_time: float
    h_obstacle: Array
    h_wall: Array


class HierarchicalController:
    """CLF-CBF-QP at the position level, virtual-to-physical mapping, CLF-CBF-QP at the
    attitude level (DESIGN §1), with the position layer at ``rates.position`` Hz."""

    def __init__(
        self,
        settings: ControllerSettings,
        vehicle: VehicleParams,
        reference: Reference,
        arena: Arena | None = None,
        rates: Rates | None = None,
    ) -> None:
        self.settings = settings
        self.vehicle = vehicle
        self.rates = rates if rates is not None else Rates()
        self.position = PositionController(
            settings.position, vehicle, reference, arena, settings.solver
        )
        self.attitude = AttitudeController(settings.attitude, vehicle, settings.solver)
        self.reset()

    def reset(self) -> None:
        """Forget the held position command; the next step runs the position layer."""
        self._next_update = 0
        self._period = 1.0 / self.rates.position
        self._a = np.zeros(2)
        self._u1d = self.vehicle.mass * self.vehicle.gravity
        self._phi_d = 0.0
        self._pos_diag = LayerDiagnostics()
        self.position.reset()

    def step(self, t: float, state: Array, obstacles: ObstacleSnapshot) -> Command:
        """Compute ``u = (u1, u2)`` at time ``t`` for ``state = [y, ẏ, z, ż, φ, φ̇]``."""
        start = time.perf_counter()
        if not (isinstance(state, np.ndarray) and state.dtype == np.float64):
            state = np.asarray(state, dtype=float)
        pos = self.position
        rows = pos.fill_rows(state, obstacles)
        updated = t >= self._next_update * self._period - 1e-9
        if updated:
            while self._next_update * self._period <= t + 1e-9:
                self._next_update += 1
            self._a, self._pos_diag = pos.solve(t, state, obstacles, rows)
        # The mapping runs every attitude step so that the projection uses the current roll.
        u1d, phi_d = virtual_to_physical(
            self._a,
            float(state[4]),
            self.vehicle.mass,
            self.vehicle.gravity,
            self.settings.thrust_mapping,
        )
        self._u1d, self._phi_d = u1d, phi_d
        u, att_diag = self.attitude.solve(state, u1d, phi_d, rows)
        h_obstacle, h_wall = self._barrier_values(state, obstacles, rows)
        return Command(
            u=u,
            u1d=u1d,
            phi_d=phi_d,
            a=self._a.copy(),
            position_updated=updated,
            position=self._pos_diag,
            attitude=att_diag,
            step_time=time.perf_counter() - start,
            h_obstacle=h_obstacle,
            h_wall=h_wall,
        )

    def _barrier_values(
        self, state: Array, obstacles: ObstacleSnapshot, rows: BarrierBuffers
    ) -> tuple[Array, Array]:
        """``h`` of every obstacle and wall, from the rows when they hold them."""
        s = self.settings.position
        n = obstacles.count
        if s.obstacle_barrier != "none" and s.wall_barrier and self.position.arena is not None:
            return rows.h[:n].copy(), rows.h[n : n + 4].copy()
        return self.position.barrier_values(np.array([state[0], state[2]]), obstacles)
