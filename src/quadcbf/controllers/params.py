"""From validated settings to the parameter arrays of the kernels (built once per
controller; :mod:`quadcbf.kernels.layout` names every entry).

Derived constants, computed here and nowhere else:

- the Riccati matrices of both CLFs (the CARE of a double integrator, scipy);
- ``inflation = r_vehicle + safety_margin``;
- ``a_z,max = (2 F_max / m) cos φ_max - g``, the top of the thrust polytope;
- ``a_bound``: the largest ``|a|`` the tilt cone and the thrust bounds admit
  (``max(hypot(tan φ_max (a_z,max + g), a_z,max), g)``; ``4 g`` with unlimited rotors),
  constraint selection's bound on any answer;
- the line reference's duration ``T = 1.875 |goal - start| / speed``;
- with ``lag_compensation: predictive``, the attitude loop's equivalent delay ``τ``, measured
  on the kernels' own closed loop (:func:`attitude_delay`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadcbf.certificates.riccati import care_double_integrator
from quadcbf.errors import QuadcbfError
from quadcbf.kernels import clock
from quadcbf.kernels.layout import FLAG_SIZE
from quadcbf.kernels.layout import MEMORY_SIZE
from quadcbf.kernels.layout import OBSTACLE_COLUMNS
from quadcbf.kernels.layout import PARAM_SIZE
from quadcbf.kernels.layout import PLANT_PARAM_SIZE
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import BarrierMode
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import LagCompensation
from quadcbf.kernels.layout import Mapping
from quadcbf.kernels.layout import NearSet
from quadcbf.kernels.layout import Objective
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import PlantParam
from quadcbf.kernels.layout import ReferenceKind
from quadcbf.kernels.layout import Relaxation
from quadcbf.kernels.layout import SlackMode
from quadcbf.settings import ControllerSettings
from quadcbf.settings import Rates
from quadcbf.settings import VehicleParams
from quadcbf.world.arena import Arena

Array = NDArray[np.float64]

#: The absolute primal tolerance of DAQP (its default ``primal_tol``), which the compiled
#: solver applies so that it flies DAQP's flights.
DAQP_PRIMAL_TOL = 1e-6

_BARRIER_MODES = {
    "time_varying": BarrierMode.TIME_VARYING,
    "time_invariant": BarrierMode.TIME_INVARIANT,
    "collision_cone": BarrierMode.COLLISION_CONE,
    "none": BarrierMode.NONE,
}
_SLACK_MODES = {"none": SlackMode.NONE, "shared": SlackMode.SHARED, "separate": SlackMode.SEPARATE}
_MAPPINGS = {"projection": Mapping.PROJECTION, "norm": Mapping.NORM}
_OBJECTIVES = {"clf": Objective.CLF, "nominal": Objective.NOMINAL}
_RELAXATIONS = {"prioritised": Relaxation.PRIORITISED, "uniform": Relaxation.UNIFORM}
_LAG_COMPENSATIONS = {"none": LagCompensation.NONE, "predictive": LagCompensation.PREDICTIVE}
_BACKUPS = {"brake": 0, "escape": 1}

#: The step of the lag measurement: half the tilt cone's lateral reach at hover
#: (``a_y = 0.5 tan(φ_max) g``), flown for this long (s).
LAG_STEP_FRACTION = 0.5
LAG_STEP_DURATION = 1.0


#: the vehicle's fields and their slots in the controller's and the plant's parameters
_VEHICLE_SLOTS = {
    "mass": (Param.MASS, PlantParam.MASS),
    "inertia": (Param.INERTIA, PlantParam.INERTIA),
    "arm_length": (Param.ARM, PlantParam.ARM),
    "gravity": (Param.GRAVITY, PlantParam.GRAVITY),
    "max_rotor_force": (Param.ROTOR_FORCE_MAX, PlantParam.ROTOR_FORCE_MAX),
}


@dataclass(frozen=True)
class ReferenceLaw:
    """A reference the kernels evaluate themselves: a set-point ``goal`` (``start`` None) or
    the straight line ``start → goal`` with a minimum-jerk law of peak ``speed``."""

    goal: tuple[float, float]
    start: tuple[float, float] | None = None
    speed: float = 1.0

    @property
    def duration(self) -> float:
        """``T`` of the line (s)."""
        if self.start is None:
            return 0.0
        dist = math.hypot(self.goal[0] - self.start[0], self.goal[1] - self.start[1])
        return max(1.875 * dist / self.speed, 1e-9)


def plant_params(vehicle: VehicleParams) -> Array:
    """The plant's parameter array (:class:`PlantParam`)."""
    plant = np.zeros(PLANT_PARAM_SIZE)
    for field, (_, plant_slot) in _VEHICLE_SLOTS.items():
        plant[plant_slot] = getattr(vehicle, field)
    return plant


def accel_limits(max_tilt: float, rotor_force_max: float, mass: float,
                 gravity: float) -> tuple[float, float]:
    """``(a_z,max, |a|_max)``: the top of the thrust polytope
    ``a_z,max = (2 F_max / m) cos φ_max - g`` and the largest ``|a|`` the tilt and thrust
    bounds admit, ``max(hypot(tan φ_max (a_z,max + g), a_z,max), g)`` (``4 g`` when the
    rotors are unlimited)."""
    g = gravity
    az_max = (2.0 * rotor_force_max / mass) * math.cos(max_tilt) - g
    tan_tilt = math.tan(max_tilt)
    if math.isfinite(az_max):
        return az_max, max(math.hypot(tan_tilt * (az_max + g), az_max), g)
    return az_max, 4.0 * g


def controller_params(
    settings: ControllerSettings,
    vehicle: VehicleParams,
    arena: Arena | None,
    rates: Rates,
    reference: ReferenceLaw | None,
    compiled_solver: bool,
    timing: bool = True,
    objective: str = "clf",
) -> tuple[Array, NDArray[np.int64]]:
    """``(params, flags)`` of a controller. ``arena`` None: no wall barriers;
    ``reference`` None: the caller supplies the reference each step; ``objective``:
    ``clf`` (the paper's controller) or ``nominal`` (the position layer filters a nominal
    acceleration the caller supplies)."""
    ps, at = settings.position, settings.attitude
    params = np.zeros(PARAM_SIZE)
    f_max = vehicle.max_rotor_force
    for field, (param_slot, _) in _VEHICLE_SLOTS.items():
        params[param_slot] = getattr(vehicle, field)
    params[Param.VEHICLE_RADIUS] = vehicle.collision_radius
    (params[Param.CLF_P_POS], params[Param.CLF_P_CROSS], params[Param.CLF_P_VEL]) = (
        care_double_integrator(ps.clf.q_pos, ps.clf.q_vel, ps.clf.r)
    )
    params[Param.CLF_GAMMA] = ps.clf.gamma
    params[Param.CLF_SLACK_WEIGHT] = ps.clf_slack_weight
    params[Param.CBF_ALPHA] = ps.cbf.alpha
    params[Param.CBF_BETA] = ps.cbf.beta
    params[Param.INFLATION] = vehicle.collision_radius + ps.safety_margin
    params[Param.CBF_SLACK_WEIGHT] = ps.cbf_slack_weight
    tan_tilt = math.tan(ps.max_tilt)
    params[Param.TAN_MAX_TILT] = tan_tilt
    params[Param.ACCEL_Z_MAX], params[Param.ACCEL_BOUND] = accel_limits(
        ps.max_tilt, f_max, vehicle.mass, vehicle.gravity)
    params[Param.FALLBACK_SLACK_WEIGHT] = ps.fallback_cbf_weight
    params[Param.SELECTION_HORIZON] = ps.selection_horizon
    params[Param.POSITION_PERIOD] = 1.0 / rates.position
    (params[Param.ROLL_P_POS], params[Param.ROLL_P_CROSS], params[Param.ROLL_P_VEL]) = (
        care_double_integrator(at.clf.q_pos, at.clf.q_vel, at.clf.r)
    )
    params[Param.ROLL_GAMMA] = at.clf.gamma
    params[Param.ROLL_R] = at.clf.r
    params[Param.MOMENT_WEIGHT] = at.moment_weight
    params[Param.ROLL_CLF_SLACK_WEIGHT] = at.clf_slack_weight
    params[Param.ROLL_CBF_SLACK_WEIGHT] = at.cbf_slack_weight
    params[Param.TILT_ALPHA] = at.tilt_cbf.alpha
    params[Param.TILT_BETA] = at.tilt_cbf.beta
    params[Param.ROLL_MAX_TILT] = at.max_tilt
    box = arena if arena is not None else Arena()
    params[Param.Y_MIN], params[Param.Y_MAX] = box.y_min, box.y_max
    params[Param.Z_MIN], params[Param.Z_MAX] = box.z_min, box.z_max
    params[Param.PRIMAL_TOL] = DAQP_PRIMAL_TOL
    flags = np.zeros(FLAG_SIZE, dtype=np.int64)
    if reference is None:
        flags[Flag.REFERENCE] = ReferenceKind.EXTERNAL
    else:
        params[Param.REF_GOAL_Y], params[Param.REF_GOAL_Z] = reference.goal
        if reference.start is None:
            flags[Flag.REFERENCE] = ReferenceKind.SETPOINT
        else:
            flags[Flag.REFERENCE] = ReferenceKind.LINE
            params[Param.REF_START_Y], params[Param.REF_START_Z] = reference.start
            params[Param.REF_DELTA_Y] = reference.goal[0] - reference.start[0]
            params[Param.REF_DELTA_Z] = reference.goal[1] - reference.start[1]
            params[Param.REF_DURATION] = reference.duration
    flags[Flag.CLF_SLACK_QUADRATIC] = 1 if ps.clf_slack == "quadratic" else 0
    flags[Flag.SLACK_MODE] = _SLACK_MODES[ps.cbf_slack]
    flags[Flag.BARRIER_MODE] = _BARRIER_MODES[ps.obstacle_barrier]
    flags[Flag.WALLS] = 1 if (ps.wall_barrier and arena is not None) else 0
    flags[Flag.ATTITUDE_OBSTACLES] = 1 if at.obstacle_barrier else 0
    flags[Flag.ATTITUDE_TILT] = 1 if at.tilt_barrier else 0
    flags[Flag.MAPPING] = _MAPPINGS[settings.thrust_mapping]
    flags[Flag.SELECTION] = 1 if ps.selection else 0
    flags[Flag.NEAR_SET] = NearSet.ALL_VALUES if ps.near_set else NearSet.OFF
    flags[Flag.TIMING] = 1 if (timing and clock.AVAILABLE) else 0
    flags[Flag.SOLVER_COMPILED] = 1 if compiled_solver else 0
    if objective not in _OBJECTIVES:
        raise QuadcbfError(f"objective: unknown objective '{objective}' (use clf or nominal)")
    flags[Flag.OBJECTIVE] = _OBJECTIVES[objective]
    flags[Flag.RELAXATION] = _RELAXATIONS[ps.relaxation]
    params[Param.SECONDS_PER_CYCLE] = clock.seconds_per_cycle() if flags[Flag.TIMING] else 0.0
    flags[Flag.LAG_COMPENSATION] = _LAG_COMPENSATIONS[ps.lag_compensation]
    flags[Flag.BACKUP] = _BACKUPS[ps.backup]
    params[Param.BACKUP_GAP] = ps.backup_gap
    if flags[Flag.LAG_COMPENSATION] != LagCompensation.NONE:
        params[Param.LAG_TIME] = attitude_delay(params, flags, vehicle, rates)
    return params, flags


def attitude_response(
    params: Array, flags: NDArray[np.int64], vehicle: VehicleParams, rates: Rates
) -> tuple[Array, float]:
    """``(y, dt)``: the attitude loop's normalised lateral step response, one sample an
    attitude period (:func:`quadcbf.kernels.response.step_response`: the controller's own
    attitude layer and the plant kernel, from hover, a step of
    ``a_y = LAG_STEP_FRACTION tan(φ_max) g`` held for ``LAG_STEP_DURATION`` s)."""
    from quadcbf.kernels.regions import scratch_sizes
    from quadcbf.kernels.response import step_response

    dt = 1.0 / rates.attitude
    floats, ints = scratch_sizes(4)
    scratch_f = np.zeros(floats)
    scratch_i = np.zeros(ints, dtype=np.int64)
    scratch_i[0] = 4
    out = np.zeros(max(2, round(LAG_STEP_DURATION / dt)))
    step = LAG_STEP_FRACTION * params[Param.TAN_MAX_TILT] * params[Param.GRAVITY]
    step_response(
        params, flags.copy(), plant_params(vehicle), step, dt, rates.plant_substeps,
        np.zeros(MEMORY_SIZE), scratch_f, scratch_i, np.zeros((0, OBSTACLE_COLUMNS)),
        np.zeros(STATE_SIZE), out,
    )
    return out, dt


def attitude_delay(
    params: Array, flags: NDArray[np.int64], vehicle: VehicleParams, rates: Rates
) -> float:
    """The attitude loop's equivalent delay ``τ = ∫ (1 - y/y(∞)) dt`` (s) of its step
    response (:func:`attitude_response`; :func:`quadcbf.kernels.lag.equivalent_delay`)."""
    from quadcbf.kernels.lag import equivalent_delay

    response, dt = attitude_response(params, flags, vehicle, rates)
    tau = float(equivalent_delay(response, dt))
    if not (math.isfinite(tau) and 0.0 <= tau < LAG_STEP_DURATION):
        raise QuadcbfError(
            f"controller.position.lag_compensation: the attitude loop's step response does "
            f"not settle within {LAG_STEP_DURATION:g} s (equivalent delay {tau:g} s)"
        )
    return tau
