"""A safety filter any policy can call: the nearest safe command to a nominal one.

A planner, a tracking law or a learned policy proposes a *nominal* command; the filter
returns the command nearest to it that every barrier admits. It is the position layer of
the hierarchical controller with the objective ``|a - a_nom|²`` in place of the CLF
(:class:`~quadcbf.controllers.HierarchicalController` with ``objective="nominal"``), so it
runs the same compiled kernels as every flight: the same obstacle and wall HOCBF rows
``ḧ + βḣ + αh >= 0``, tilt cone and thrust bounds, constraint selection with re-solves,
the relaxed retry and the emergency brake::

    minimise   |a - a_nom|²
    subject to G_j a >= c_j                          obstacle and wall HOCBFs
               ±a_y - tan(φ_max) a_z <= tan(φ_max) g tilt cone
               -g <= a_z <= (u1_max/m) cos(φ_max) - g thrust bounds

The nominal may be given three ways:

- :meth:`SafetyFilter.filter`: a virtual acceleration ``a_nom = (ÿ, z̈)``;
- :meth:`SafetyFilter.filter_inputs`: physical inputs ``u_nom = (u1, u2)``, mapped through
  the plant at the current roll, ``a_nom = (-(u1/m) sin φ, (u1/m) cos φ - g)`` (``u2``
  has no instantaneous effect on the position);
- :meth:`SafetyFilter.filter_thrust_roll`: a thrust and a roll ``(u1, φ_d)``,
  ``a_nom = (-(u1/m) sin φ_d, (u1/m) cos φ_d - g)``.

With ``physical=True`` (the default for the last two) the attitude layer then turns the
safe acceleration into rotor inputs ``u = (u1, u2)`` (the mapping of paper eqs. 7-9 and
the attitude CLF-CBF-QP), which :attr:`FilterResult.u` holds.

The filter keeps the controller's memory between calls (the last answer guides constraint
selection), so within one flight ``t`` must not go backwards; call :meth:`SafetyFilter.reset`
to start another.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadcbf.controllers import HierarchicalController
from quadcbf.controllers import SetPoint
from quadcbf.controllers.diagnostics import LayerDiagnostics
from quadcbf.errors import QuadcbfError
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import Fallback
from quadcbf.kernels.layout import QPStatus
from quadcbf.kernels.layout import State
from quadcbf.settings import ControllerSettings
from quadcbf.settings import Rates
from quadcbf.settings import VehicleParams
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]

__all__ = ["FilterResult", "SafetyFilter"]

#: how far (m/s², relative to ``1 + |a_nom|``) the safe acceleration may move from the
#: nominal before the filter counts as having intervened
INTERVENTION_TOL = 1e-7


@dataclass(frozen=True)
class FilterResult:
    """One filtered command and what produced it.

    ``a``: the safe virtual acceleration; ``a_nominal``: the nominal it was filtered from;
    ``intervened``: whether ``a`` differs from ``a_nominal`` (beyond
    :data:`INTERVENTION_TOL`); ``correction``: ``|a - a_nominal|``; ``active``: the
    constraints holding with equality (``obstacle[j]``, ``wall[i]``, ``tilt``, ``thrust``);
    ``status``: the first QP solve's status; ``fallback``: ``NONE``, ``RELAXED`` (the
    barrier rows were softened: ``slack`` says by how much) or ``EMERGENCY`` (no admissible
    acceleration: a brake); ``h_obstacle``/``h_wall``: the barrier values at ``state``;
    ``u``: the physical inputs of the attitude layer (``None`` unless asked for);
    ``u1d``, ``phi_d``: the mapping's desired thrust and roll of ``a``.
    """

    a: Array
    a_nominal: Array
    intervened: bool
    correction: float
    h_obstacle: Array
    h_wall: Array
    u1d: float
    phi_d: float
    position: LayerDiagnostics
    u: Array | None = None
    attitude: LayerDiagnostics | None = None

    # the position layer's diagnostics, read from ``position`` (one source)
    @property
    def active(self) -> tuple[str, ...]:
        """The constraints holding with equality at ``a``."""
        return self.position.active

    @property
    def status(self) -> QPStatus:
        """The first QP solve's status."""
        return self.position.status

    @property
    def fallback(self) -> Fallback:
        """The fallback the position layer took (``NONE``: the QP was solved)."""
        return self.position.fallback

    @property
    def slack(self) -> float:
        """How far the barrier rows were softened (the position layer's barrier slack)."""
        return self.position.cbf_slack

    @property
    def rows_in_qp(self) -> int:
        """Barrier rows constraint selection let into the QP."""
        return self.position.rows_in_qp

    @property
    def rows_total(self) -> int:
        """Barrier rows there were."""
        return self.position.rows_total

    @property
    def safe(self) -> bool:
        """Whether every hard barrier held (no relaxed retry and no emergency brake)."""
        return self.fallback == Fallback.NONE


def _finite_vector(name: str, value: object, size: int) -> Array:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise QuadcbfError(f"{name}: expected {size} finite numbers, got {value!r}") from None
    if v.shape != (size,) or not np.all(np.isfinite(v)):
        raise QuadcbfError(f"{name}: expected {size} finite numbers, got {value!r}")
    return v


class SafetyFilter:
    """The safe command nearest to a nominal one (module docstring).

    ``settings``: the controller settings whose position layer (barriers, ``(α, β)``,
    safety margin, tilt, selection, slack and fallback options) and attitude layer define
    the filter (default :class:`~quadcbf.settings.ControllerSettings`); ``vehicle``: the
    vehicle (its mass, rotor limits and collision radius); ``arena``: the walls as
    barriers (``None``: no walls); ``rates``: the loop rates (the attitude layer's period).
    """

    def __init__(
        self,
        settings: ControllerSettings | None = None,
        vehicle: VehicleParams | None = None,
        arena: Arena | None = None,
        rates: Rates | None = None,
    ) -> None:
        settings = ControllerSettings() if settings is None else settings
        vehicle = VehicleParams() if vehicle is None else vehicle
        if not isinstance(settings, ControllerSettings):
            raise QuadcbfError(
                f"settings: expected ControllerSettings, got {type(settings).__name__}"
            )
        if not isinstance(vehicle, VehicleParams):
            raise QuadcbfError(f"vehicle: expected VehicleParams, got {type(vehicle).__name__}")
        if arena is not None and not isinstance(arena, Arena):
            raise QuadcbfError(f"arena: expected Arena or None, got {type(arena).__name__}")
        if rates is not None and not isinstance(rates, Rates):
            raise QuadcbfError(f"rates: expected Rates or None, got {type(rates).__name__}")
        self.settings = settings
        self.vehicle = vehicle
        self.arena = arena
        self.controller = HierarchicalController(
            settings,
            vehicle,
            SetPoint(np.zeros(2)),  # unused: the nominal objective has no CLF row
            arena,
            rates,
            objective="nominal",
        )
        self.rates = self.controller.rates

    def reset(self) -> None:
        """Start a new flight (time may start again from any value)."""
        self.controller.reset()

    def filter(
        self,
        t: float,
        state: Array,
        obstacles: ObstacleSnapshot | None,
        a_nominal: Array,
        physical: bool = False,
    ) -> FilterResult:
        """The safe virtual acceleration nearest to ``a_nominal = (ÿ, z̈)`` at time ``t``,
        state ``[y, ẏ, z, ż, φ, φ̇]`` and ``obstacles`` (``None``: none); with
        ``physical`` also the attitude layer's inputs ``u``. Each input is checked
        (:class:`~quadcbf.errors.QuadcbfError` naming it)."""
        time = self._time(t)
        x = _finite_vector("state", state, STATE_SIZE)
        snap = self._obstacles(obstacles)
        a_nom = _finite_vector("a_nominal", a_nominal, 2)
        self.controller.set_nominal(a_nom)
        cmd = self.controller.step(time, x, snap, part="full" if physical else "position")
        a = cmd.a
        correction = float(np.linalg.norm(a - a_nom))
        return FilterResult(
            a=a,
            a_nominal=a_nom,
            intervened=correction > INTERVENTION_TOL * (1.0 + float(np.linalg.norm(a_nom))),
            correction=correction,
            h_obstacle=cmd.h_obstacle,
            h_wall=cmd.h_wall,
            u1d=cmd.u1d,
            phi_d=cmd.phi_d,
            position=cmd.position,
            u=cmd.u if physical else None,
            attitude=cmd.attitude if physical else None,
        )

    def filter_inputs(
        self,
        t: float,
        state: Array,
        obstacles: ObstacleSnapshot | None,
        u_nominal: Array,
        physical: bool = True,
    ) -> FilterResult:
        """Filter physical inputs ``u_nom = (u1, u2)``: their acceleration at the current
        roll, ``(-(u1/m) sin φ, (u1/m) cos φ - g)``, is filtered; with ``physical`` the
        result's ``u`` is the safe input of the attitude layer."""
        x = _finite_vector("state", state, STATE_SIZE)
        u = _finite_vector("u_nominal", u_nominal, 2)
        return self.filter(t, x, obstacles, self._accel(u[0], x[State.PHI]), physical)

    def filter_thrust_roll(
        self,
        t: float,
        state: Array,
        obstacles: ObstacleSnapshot | None,
        nominal: Array,
        physical: bool = True,
    ) -> FilterResult:
        """Filter a thrust and roll ``(u1, φ_d)``: the acceleration they make,
        ``(-(u1/m) sin φ_d, (u1/m) cos φ_d - g)``, is filtered."""
        x = _finite_vector("state", state, STATE_SIZE)
        u1_phi = _finite_vector("nominal", nominal, 2)
        return self.filter(t, x, obstacles, self._accel(u1_phi[0], u1_phi[1]), physical)

    def _accel(self, u1: float, phi: float) -> Array:
        if u1 < 0.0:
            raise QuadcbfError(f"u1: thrust must be >= 0, got {u1:g}")
        m, g = self.vehicle.mass, self.vehicle.gravity
        return np.array([-(u1 / m) * math.sin(phi), (u1 / m) * math.cos(phi) - g])

    @staticmethod
    def _time(t: float) -> float:
        try:
            time = float(t)
        except (TypeError, ValueError):
            raise QuadcbfError(f"t: expected a finite number, got {t!r}") from None
        if not math.isfinite(time):
            raise QuadcbfError(f"t: expected a finite number, got {t!r}")
        return time

    @staticmethod
    def _obstacles(obstacles: ObstacleSnapshot | None) -> ObstacleSnapshot:
        if obstacles is None:
            return ObstacleSnapshot.empty()
        if not isinstance(obstacles, ObstacleSnapshot):
            raise QuadcbfError(
                f"obstacles: expected an ObstacleSnapshot or None, got {type(obstacles).__name__}"
            )
        return obstacles
