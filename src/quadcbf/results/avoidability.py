"""The avoidability oracle (issue 8): was a collision the controller's fault?

For a flight that collided at ``t_hit``, the oracle restarts from the logged state at
``t0 = t_hit - L`` for a few lead times ``L`` and searches a family of escape manoeuvres
flown on the true plant (:func:`quadcbf.kernels.plant.integrate`, rotor forces clipped by
:func:`quadcbf.kernels.plant.saturate`), against the obstacles' TRUE future motion (the
scenario's motion laws, ``make_obstacles(scenario).at(t)``) and the arena's walls, ground and
ceiling. A manoeuvre *escapes* when the vehicle's disc stays clear of every obstacle and every
side of the arena (gap ``> 0``) from ``t0`` to ``t_hit + after_s``.

**The search family** (:class:`Family`, every value below a default):

- ``len(segments)`` free pieces (0.5 s then 0.5 s), each holding one command from a grid:
  a total-thrust level ``u1 = f * u1_max`` (``f`` in 0.1, 0.5, 0.9; ``u1_max = 2 F_max``, or
  ``2.5 m g`` for the unlimited actuator) and a roll target ``φ_d`` (-50, -30, -15, 0, 15, 30,
  50 degrees), or the *brake* command below; then the brake until the end of the horizon.
- Roll is not commanded directly: a roll PD (natural frequency 30 rad/s, damping 0.9) asks
  ``u2 = I (k_p (φ_d - φ) - k_d φ̇)``, and the rotor forces are clipped to ``[0, F_max]``,
  so the manoeuvre obeys the vehicle's rotor limits and its roll dynamics.
- The brake: ``a_d = -k_v v`` (``k_v = 2 /s``), thrust vector ``m (a_d + g e_z)``, its tilt
  clipped to 45°, its magnitude to ``[0, u1_max]``; the same roll PD.
- Inputs are held 1 ms (the attitude rate) and integrated by one RK4 step; clearances are
  checked every 10 ms on the obstacles' exact positions at those instants.

That is ``(3 * 7 + 1) ** 2 = 484`` manoeuvres per lead time, all enumerated (branch and
bound only skips the rest of a manoeuvre that cannot beat the best one found). A negative
answer means **no escape found in this family**, not a proof that none exists; a positive
answer is a proof (a concrete input sequence within the limits, flown on the plant model).

**What is reported** (:class:`Avoidability`, and the metric keys of :func:`metrics`):

- ``collision_avoidable``: an escape was found from at least one lead time (the controller's
  fault: a manoeuvre within the limits avoided the hit).
- ``collision_escape_margin_m``: the best manoeuvre's minimum clearance, the largest over the
  lead times (positive iff avoidable).
- ``collision_escape_lead_s``: the shortest lead time from which an escape was found (how long
  before the hit the controller could still have saved the flight); ``None`` if none.
- ``collision_unavoidable_from_s``: the earliest tested time ``t0`` from which no lead time up
  to the hit has an escape (``t_hit - L`` for the largest such ``L``); ``None`` when an escape
  exists even from the shortest lead.
- ``collision_time_s``: ``t_hit``, the first logged instant with a negative clearance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.kernels.escape import ROLL_WN
from quadcbf.kernels.escape import ROLL_ZETA
from quadcbf.kernels.escape import rollout
from quadcbf.kernels.escape import search
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import PlantParam
from quadcbf.kernels.layout import State
from quadcbf.results.log import RunLog

Array = NDArray[np.float64]

BRAKE = -1  # the command index of the brake in a plan


@dataclass(frozen=True)
class Family:
    """The escape-manoeuvre family and its resolution (see the module docstring)."""

    leads: tuple[float, ...] = (0.1, 0.25, 0.5, 1.0, 2.0)
    segments: tuple[float, ...] = (0.5, 0.5)
    thrust_fractions: tuple[float, ...] = (0.1, 0.5, 0.9)
    roll_deg: tuple[float, ...] = (-50.0, -30.0, -15.0, 0.0, 15.0, 30.0, 50.0)
    after_s: float = 1.0
    dt: float = 1e-3
    check_every: int = 10
    roll_wn: float = ROLL_WN
    roll_zeta: float = ROLL_ZETA
    brake_gain: float = 2.0
    brake_tilt_deg: float = 45.0
    unlimited_thrust_to_weight: float = 2.5

    def commands(self, plant: Array) -> tuple[Array, Array]:
        """``(u1, φ_d)`` of every grid command (the brake is not among them)."""
        u1_max = thrust_max(plant, self.unlimited_thrust_to_weight)
        u1 = np.array([f * u1_max for f in self.thrust_fractions for _ in self.roll_deg])
        phi = np.array([math.radians(a) for _ in self.thrust_fractions for a in self.roll_deg])
        return u1, phi

    @property
    def size(self) -> int:
        """Manoeuvres per lead time."""
        return (len(self.thrust_fractions) * len(self.roll_deg) + 1) ** len(self.segments)


def thrust_max(plant: Array, unlimited_ratio: float) -> float:
    """``2 F_max``, or ``unlimited_ratio * m g`` for the unlimited actuator."""
    f_max = float(plant[PlantParam.ROTOR_FORCE_MAX])
    if math.isfinite(f_max):
        return 2.0 * f_max
    return unlimited_ratio * float(plant[PlantParam.MASS] * plant[PlantParam.GRAVITY])


@dataclass
class LeadResult:
    """The search from one lead time."""

    lead_s: float
    t0: float
    margin_m: float
    plan: list[int]

    @property
    def escaped(self) -> bool:
        return self.margin_m > 0.0


@dataclass
class Avoidability:
    """The oracle's verdict on one collision."""

    t_hit: float
    leads: list[LeadResult] = field(default_factory=list)
    family_size: int = 0

    @property
    def avoidable(self) -> bool:
        return any(r.escaped for r in self.leads)

    @property
    def escape_margin_m(self) -> float | None:
        return max((r.margin_m for r in self.leads), default=None)

    @property
    def escape_lead_s(self) -> float | None:
        return min((r.lead_s for r in self.leads if r.escaped), default=None)

    @property
    def unavoidable_from_s(self) -> float | None:
        """``t_hit - L`` for the largest tested ``L`` such that no lead ``<= L`` escapes."""
        out = None
        for r in sorted(self.leads, key=lambda r: r.lead_s):
            if r.escaped:
                break
            out = r.t0
        return out

    def metrics(self) -> dict[str, Any]:
        return {
            "collision_avoidable": self.avoidable,
            "collision_escape_margin_m": self.escape_margin_m,
            "collision_escape_lead_s": self.escape_lead_s,
            "collision_unavoidable_from_s": self.unavoidable_from_s,
            "collision_time_s": self.t_hit,
        }


def ensure_fresh() -> None:
    """The rollout and the search are kernels (:mod:`quadcbf.kernels.escape`): numba's
    cache of the kernels is checked once per process
    (:func:`quadcbf.kernels.cache.ensure_fresh`)."""
    from quadcbf.kernels import cache

    cache.ensure_fresh()


class Oracle:
    """Searches escapes for one scenario's world (true motions, arena, plant)."""

    def __init__(self, scenario: Any, family: Family | None = None) -> None:
        from quadcbf.controllers.params import plant_params
        from quadcbf.scenarios.builder import make_obstacles

        ensure_fresh()
        self.family = family or Family()
        self.plant = plant_params(scenario.vehicle)
        self.radius = float(scenario.vehicle.collision_radius)
        a = scenario.arena
        self.arena = np.array([a.y_min, a.y_max, a.z_min, a.z_max], dtype=float)
        self.field = make_obstacles(scenario)
        f = self.family
        self.u1_cmd, self.phi_cmd = f.commands(self.plant)
        kp = f.roll_wn**2
        kd = 2.0 * f.roll_zeta * f.roll_wn
        self.gains = np.array([
            kp, kd, f.brake_gain, math.radians(f.brake_tilt_deg),
            thrust_max(self.plant, f.unlimited_thrust_to_weight),
        ])
        self.seg_steps = np.array([round(s / f.dt) for s in f.segments], dtype=np.int64)

    def tables(self, t0: float, n_checks: int) -> Array:
        """The true obstacle tables at ``t0 + i * check_every * dt``, ``i = 0..n_checks``."""
        h = self.family.check_every * self.family.dt
        return np.stack([self.field.at(t0 + i * h).table for i in range(n_checks + 1)])

    def best(self, x0: Array, t0: float, t_end: float) -> tuple[float, NDArray[np.int64]]:
        """The best manoeuvre from ``(t0, x0)`` kept clear until ``t_end``."""
        f = self.family
        n_checks = max(1, math.ceil((t_end - t0) / (f.check_every * f.dt) - 1e-9))
        n_steps = n_checks * f.check_every
        x = np.ascontiguousarray(x0, dtype=float)
        margin, plan = search(
            x, self.plant, self.u1_cmd, self.phi_cmd, self.seg_steps, n_steps, f.dt,
            f.check_every, self.tables(t0, n_checks), self.radius, self.arena, self.gains,
        )
        return float(margin), plan

    def evaluate(self, x0: Array, t0: float, t_end: float, plan: list[int]) -> float:
        """The minimum clearance of one plan (no early stop)."""
        f = self.family
        n_checks = max(1, math.ceil((t_end - t0) / (f.check_every * f.dt) - 1e-9))
        return float(rollout(
            np.ascontiguousarray(x0, dtype=float), self.plant, self.u1_cmd, self.phi_cmd,
            np.array(plan, dtype=np.int64), self.seg_steps, n_checks * f.check_every, f.dt,
            f.check_every, self.tables(t0, n_checks), self.radius, self.arena, self.gains,
            -np.inf,
        ))


def logged_state(log: RunLog, k: int) -> Array:
    """The logged state of row ``k``."""
    x = np.empty(STATE_SIZE)
    for s, name in ((State.Y, "y"), (State.VY, "vy"), (State.Z, "z"), (State.VZ, "vz"),
                    (State.PHI, "phi"), (State.OMEGA, "omega")):
        x[s] = log[name][k]
    return x


def hit_index(log: RunLog, scenario: Any) -> int | None:
    """The first logged row with a negative clearance to an obstacle or a side of the arena
    (the true geometry, as the metrics measure it: the flight's own per-step clearance
    where the log has it, so also for a log without per-obstacle columns), or ``None``."""
    from quadcbf.results.metrics import nearest_obstacle
    from quadcbf.runner import geometry_of

    geometry = geometry_of(scenario)
    nearest = nearest_obstacle(log, geometry, logged_clearance=True)
    y, z = log["y"], log["z"]
    y0, y1, z0, z1 = geometry.arena
    low = np.minimum.reduce([y - y0, y1 - y, z - z0, z1 - z]) - geometry.vehicle_radius
    if nearest is not None:
        low = np.minimum(low, nearest[0])
    bad = np.flatnonzero(low < 0.0)
    return int(bad[0]) if bad.size else None


def assess(log: RunLog, scenario: Any, family: Family | None = None) -> Avoidability | None:
    """The oracle's verdict on a flight's collision (``None``: the flight did not collide).
    ``scenario`` is the resolved scenario the flight flew."""
    k_hit = hit_index(log, scenario)
    if k_hit is None:
        return None
    oracle = Oracle(scenario, family)
    t = log["t"]
    t_hit = float(t[k_hit])
    out = Avoidability(t_hit, family_size=oracle.family.size)
    t_end = t_hit + oracle.family.after_s
    starts: list[int] = []
    for lead in sorted(oracle.family.leads):
        # a lead longer than the flight starts from its first row (once)
        k0 = int(np.searchsorted(t, t_hit - lead + 1e-9, side="right") - 1)
        k0 = max(0, min(k0, k_hit))
        if k0 in starts:
            continue
        starts.append(k0)
        t0 = float(t[k0])
        margin, plan = oracle.best(logged_state(log, k0), t0, t_end)
        lead = round(t_hit - t0, 9)
        out.leads.append(LeadResult(lead, t0, margin, [int(c) for c in plan]))
    return out


def collision_metrics(
    log: RunLog, scenario: Any, family: Family | None = None
) -> dict[str, Any]:
    """The oracle's metric keys for a collided flight; ``{}`` for a safe one (nothing is
    searched: campaigns pay only for their collisions)."""
    verdict = assess(log, scenario, family)
    return {} if verdict is None else verdict.metrics()


def assess_run(run_dir: Path, family: Family | None = None) -> Avoidability | None:
    """The verdict on a run folder (its log and its resolved scenario)."""
    from quadcbf.results.run_dir import read_run
    from quadcbf.scenarios.loader import validate

    log, _, scenario = read_run(Path(run_dir))
    return assess(log, validate(scenario), family)
