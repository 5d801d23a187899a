"""A sensed flight (issue 9): the controller sees estimates, the truth flies a mismatched plant.

:class:`SensedSimulator` runs :class:`quadcbf.simulator.Simulator`'s loop, the same kernels
in the same order, with three things inserted (docs/sensing.md):

1. **sensing → estimation** between the truth and ``controller.step``: the sensors
   (:class:`quadcbf.sensing.Sensors`) measure the true state and detect the true obstacles
   with noise, latency and dropouts; the vehicle estimator
   (:class:`quadcbf.estimation.VehicleEstimator`) and the obstacle tracker
   (:class:`quadcbf.estimation.ObstacleTracker`) turn them into the state and obstacle
   table the controller is given. With ``compensate_latency`` both are predicted forward
   by the sensing + actuation latency, through the inputs already sent. The estimator's
   prediction is given what the rotors deliver for those inputs: the sent inputs, or with
   ``sensing.model_motor_time_constant_s`` their first-order lag
   (:class:`quadcbf.estimation.actuator.RotorLagModel`).
2. **actuation latency**: the command of tick ``k`` reaches the rotors at tick ``k + L_a``
   (before the first command arrives the rotors hold the nominal hover thrust).
3. **the true plant** (:mod:`quadcbf.kernels.true_plant`): true mass and inertia, rotor
   lag, drag, wind and a seeded gust; or MuJoCo (``plant.kind: mujoco``).

The log holds the truth (state, true obstacle centres; the metrics read only these), the
applied input (the delayed command, saturated by the true rotor limits: ``u1_cmd``/``u2_cmd``
are the delayed commands), and, additively, the estimates: ``est_y ... est_omega`` (what
the controller was given), ``est_obs_y``/``est_obs_z``, ``est_obs_vy``/``est_obs_vz``, the
true rotor forces ``rotor_left``/``rotor_right`` and the filter's ``nees`` (at its stamp).
``h_obstacle``/``h_wall`` are the controller's barrier values (on its estimates).

With an empty ``sensing:`` and ``plant:`` block the flight is :class:`Simulator`'s bit
for bit (tested).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from dataclasses import field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.controllers.hierarchical import HierarchicalController
from quadcbf.controllers.params import accel_limits
from quadcbf.errors import QuadcbfError
from quadcbf.estimation.actuator import RotorLagModel
from quadcbf.estimation.margin import inflate
from quadcbf.estimation.margin import obstacle_position_variances
from quadcbf.estimation.margin import robust_margins
from quadcbf.estimation.margin import vehicle_position_covariance
from quadcbf.estimation.tracker import ObstacleTracker
from quadcbf.estimation.vehicle import VehicleEstimator
from quadcbf.estimation.vehicle import add_bias
from quadcbf.estimation.vehicle import propagate
from quadcbf.kernels.flight import FLYING
from quadcbf.kernels.flight import WHOLE_TABLE
from quadcbf.kernels.flight import settle
from quadcbf.kernels.layout import MISMATCH_SIZE
from quadcbf.kernels.layout import STATE_SIZE
from quadcbf.kernels.layout import TRUE_STATE_SIZE
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Mismatch
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import PlantParam
from quadcbf.kernels.plant import finite_state
from quadcbf.kernels.plant import rotor_forces
from quadcbf.kernels.true_plant import integrate as true_integrate
from quadcbf.results.log import RunLog
from quadcbf.scenarios.schema import PlantSpec
from quadcbf.scenarios.schema import Scenario
from quadcbf.scenarios.schema import SensingSpec
from quadcbf.sensing.model import Sensors
from quadcbf.simulator import NON_FINITE_STOP
from quadcbf.simulator import FlightTicks
from quadcbf.simulator import Outcome
from quadcbf.simulator import SimulationResult
from quadcbf.simulator import Simulator
from quadcbf.simulator import hit_name
from quadcbf.simulator import world_array
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]

#: Stream tags of the scenario seed (so sensing noise and gusts are independent of the
#: random obstacle field, which uses the bare seed).
SENSING_STREAM = 9
GUST_STREAM = 91

STATE_NAMES = ("y", "vy", "z", "vz", "phi", "omega")


def true_plant_arrays(vehicle_plant: Array, spec: PlantSpec) -> tuple[Array, Array]:
    """``(plant, mismatch)``: the true plant's :class:`PlantParam` array (true mass and
    inertia) and its :class:`Mismatch` array (the wind column is the constant wind)."""
    plant = vehicle_plant.copy()
    plant[PlantParam.MASS] *= 1.0 + spec.mass_error
    plant[PlantParam.INERTIA] *= 1.0 + spec.inertia_error
    mismatch = np.zeros(MISMATCH_SIZE)
    mismatch[Mismatch.MOTOR_TIME_CONSTANT] = spec.motor_time_constant_s
    mismatch[Mismatch.DRAG] = spec.drag_coefficient
    mismatch[Mismatch.WIND_Y] = spec.wind_mps[0]
    mismatch[Mismatch.WIND_Z] = spec.wind_mps[1]
    return plant, mismatch


class Gust:
    """An Ornstein-Uhlenbeck gust per axis, exact discretisation over a tick:
    ``g⁺ = e^{-dt/T} g + σ sqrt(1 - e^{-2dt/T}) n``, ``g(0) ~ N(0, σ²)``."""

    def __init__(self, sigma: float, correlation_time: float, dt: float,
                 rng: np.random.Generator) -> None:
        self.decay = float(np.exp(-dt / correlation_time))
        self.kick = sigma * float(np.sqrt(1.0 - self.decay**2))
        self.rng = rng
        self.value = sigma * rng.standard_normal(2)

    def advance(self) -> Array:
        """The gust over the next tick."""
        out = self.value.copy()
        self.value = self.decay * self.value + self.kick * self.rng.standard_normal(2)
        return out


@dataclass
class SensedResult(SimulationResult):
    """A sensed flight: :class:`SimulationResult` plus the inputs applied (for replay)."""

    applied: Array = field(default_factory=lambda: np.zeros((0, 2)))


class SensedSimulator:
    """A :class:`Simulator`'s flight with sensing, estimation and a true plant (module
    docstring)."""

    def __init__(self, base: Simulator, sensing: SensingSpec | None, plant: PlantSpec | None,
                 seed: int) -> None:
        self.base = base
        self.sensing = sensing if sensing is not None else SensingSpec()
        self.plant_spec = plant if plant is not None else PlantSpec()
        self.seed = seed

    def run(self, x0: Array, progress: Callable[[float], None] | None = None) -> SensedResult:
        """Fly from ``x0``; returns the log (truth + estimates) and the outcome."""
        controller = self.base.controller
        compensation = None
        if self.sensing.estimate_disturbance:
            if not isinstance(controller, HierarchicalController):
                raise QuadcbfError("sensing.estimate_disturbance: needs the hierarchical "
                                   "controller (it compensates through the controller's model)")
            compensation = DisturbanceCompensation(controller)
        try:
            return self._fly(x0, progress, compensation)
        finally:
            if compensation is not None:
                compensation.restore()

    def _fly(self, x0: Array, progress: Callable[[float], None] | None,
             compensation: DisturbanceCompensation | None) -> SensedResult:
        sim = self.base
        spec = self.sensing
        rates = sim.rates
        dt = 1.0 / rates.attitude
        substeps = rates.plant_substeps
        n_ticks = round(sim.duration * rates.attitude)
        n_obs = len(sim.obstacles)
        log = RunLog.recorder(n_ticks + 1, n_obs, sim.obstacle_columns)
        model = sim.plant.packed  # the controller's model
        true_plant, mismatch = true_plant_arrays(model, self.plant_spec)
        world = world_array(sim.arena, sim.radius, sim.goal, sim.stop_at_goal)
        controller = sim.controller
        if isinstance(controller, HierarchicalController):
            controller.ensure_capacity(n_obs)
        controller.reset()

        sensors = Sensors(spec, dt, n_obs, np.random.default_rng([self.seed, SENSING_STREAM]))
        latency, act = sensors.latency, sensors.actuation_latency
        # compensated: predict the estimates (stamped k - L) to k + L_a, the tick the command
        # of tick k acts, through the inputs already sent (all known by then)
        lead = spec.compensate_latency and latency + act > 0
        gp = self.plant_spec
        gust = (Gust(gp.gust_mps, gp.gust_time_s, dt,
                     np.random.default_rng([self.seed, GUST_STREAM])) if gp.gust_mps > 0 else None)
        mujoco = None
        if gp.kind == "mujoco":
            from quadcbf.mujoco_plant import MujocoPlant

            mujoco = MujocoPlant(true_plant, dt / substeps)

        x = np.zeros(TRUE_STATE_SIZE)
        x[:STATE_SIZE] = x0
        hover = model[PlantParam.MASS] * model[PlantParam.GRAVITY]
        x[STATE_SIZE:] = rotor_forces(hover, 0.0, true_plant)
        if mujoco is not None:
            mujoco.reset(x)
        commands = np.zeros((n_ticks + 1, 2))  # what the controller asked at tick k
        applied = np.zeros((n_ticks + act + 2, 2))  # what the rotors are sent at tick k
        applied[:, 0] = hover  # nominal hover until the first command arrives
        # what the controller's rotor model says they deliver for ``applied`` (tick means)
        rotors = RotorLagModel(spec.model_motor_time_constant_s, dt, applied, applied[0])
        extra = {
            **{f"est_{name}": np.full(n_ticks + 1, np.nan) for name in STATE_NAMES},
            "est_t": np.full(n_ticks + 1, np.nan),
            "nees": np.full(n_ticks + 1, np.nan),
            "rotor_left": np.full(n_ticks + 1, np.nan),
            "rotor_right": np.full(n_ticks + 1, np.nan),
            "est_obs_y": np.full((n_ticks + 1, n_obs), np.nan),
            "est_obs_z": np.full((n_ticks + 1, n_obs), np.nan),
            "est_obs_vy": np.full((n_ticks + 1, n_obs), np.nan),
            "est_obs_vz": np.full((n_ticks + 1, n_obs), np.nan),
        }
        if spec.estimate_disturbance:
            extra["est_dy"] = np.full(n_ticks + 1, np.nan)
            extra["est_dz"] = np.full(n_ticks + 1, np.nan)
        if spec.robust_margin_sigma > 0:
            extra["robust_margin"] = np.full((n_ticks + 1, n_obs), np.nan)
        truth_history = np.zeros((n_ticks + 1, STATE_SIZE))

        kalman = spec.resolved_estimator() == "kalman"
        tracking = spec.resolved_tracker()
        estimator = (VehicleEstimator(x0, np.diag((sensors.sigma + 1e-3) ** 2),
                                      sensors.state_covariance + 1e-12 * np.eye(STATE_SIZE),
                                      dt, model, spec.process_noise_accel, spec.process_noise_roll,
                                      spec.disturbance_process_noise
                                      if spec.estimate_disturbance else None)
                     if kalman else None)
        raw_state = (0, np.array(x0, dtype=float))  # estimator 'none': last measurement
        snap0 = sim.obstacles.at(0.0)
        tracker = None
        if tracking != "none" and n_obs:
            first = snap0.table[:, Obstacle.CENTRE_Y : Obstacle.CENTRE_Z + 1] + (
                spec.obstacle_position_noise_m
                * np.random.default_rng([self.seed, SENSING_STREAM, 1]).standard_normal((n_obs, 2)))
            tracker = ObstacleTracker(tracking, first, spec.obstacle_position_noise_m,
                                      spec.obstacle_process_noise, dt)
        raw_detection = (0, snap0.table.copy())  # tracker 'none': last detection

        clock = FlightTicks(n_ticks, dt, sim.obstacles, x, progress)
        for k, t, snap in clock:
            truth_history[k] = x[:STATE_SIZE]
            # -- sensing and estimation: what the controller is given at tick k
            sensors.sense(k, x, snap.table)
            target = k + act  # the tick the estimate is predicted to (when compensating)
            delivered = rotors.extend_to(target)  # all inputs up to the target are sent
            for stamp, z in sensors.state_arrivals(k):
                if estimator is not None:
                    estimator.predict_to(stamp, delivered)
                    estimator.correct(z)
                    extra["nees"][stamp] = estimator.nees(truth_history[stamp])
                else:
                    raw_state = (stamp, z)
            if estimator is not None:
                x_hat = estimator.x[:STATE_SIZE].copy()
                stamp_x = estimator.stamp
            else:
                stamp_x, x_hat = raw_state[0], raw_state[1].copy()
            if lead:
                propagate(x_hat, delivered, stamp_x, max(target - stamp_x, 0), dt, model)
                if compensation is not None and estimator is not None:
                    add_bias(x_hat, estimator.bias, max(target - stamp_x, 0) * dt)
            table = self._obstacle_estimate(sensors, tracker, k, target if lead else None, dt,
                                            snap.table)
            if tracker is None:
                arrived = sensors.detection_arrivals(k)
                if arrived:
                    raw_detection = (arrived[-1][0], arrived[-1][2])
                table = self._extrapolate_raw(raw_detection, target if lead else None, dt)
            if spec.robust_margin_sigma > 0:
                margins = self._margins(
                    estimator.p if estimator is not None else sensors.state_covariance,
                    ((target if lead else stamp_x) - stamp_x) * dt, tracker,
                    target if lead else None, dt, n_obs)
                extra["robust_margin"][k] = margins
                table = inflate(table, margins)
            if compensation is not None and estimator is not None:
                bias = estimator.bias
                extra["est_dy"][k], extra["est_dz"][k] = bias
                compensation.apply(bias)
            extra["est_t"][k] = (target if lead else stamp_x) * dt
            for j, name in enumerate(STATE_NAMES):
                extra[f"est_{name}"][k] = x_hat[j]
            extra["est_obs_y"][k] = table[:, Obstacle.CENTRE_Y]
            extra["est_obs_z"][k] = table[:, Obstacle.CENTRE_Z]
            extra["est_obs_vy"][k] = table[:, Obstacle.VELOCITY_Y]
            extra["est_obs_vz"][k] = table[:, Obstacle.VELOCITY_Z]
            extra["rotor_left"][k] = x[STATE_SIZE]
            extra["rotor_right"][k] = x[STATE_SIZE + 1]
            if not (finite_state(x_hat) and np.all(np.isfinite(table))):
                # the estimate diverged: the flight stops here, logged as non-finite
                outcome, hit, hit_index = NON_FINITE_STOP
                break
            cmd = controller.step(t, x_hat, ObstacleSnapshot.from_table(table))
            # -- actuation latency: the command of tick k acts at tick k + act
            commands[k] = cmd.memory[Memory.U1], cmd.memory[Memory.U2]
            memory = cmd.memory
            if act:
                memory = cmd.memory.copy()
                memory[Memory.U1], memory[Memory.U2] = applied[k]
            u1, u2, outcome, hit, hit_index = settle(
                k, n_ticks, t, x, memory, cmd.step_time, true_plant, snap.table, cmd.values,
                world, log.arrays, *WHOLE_TABLE,
            )
            # the (saturated) input the rotors are sent at tick k + act, known from now on
            applied[k + act] = commands[k] if act else (u1, u2)
            if act:
                applied[k + act] = _saturated(applied[k + act], true_plant)
            log.length = k + 1
            if outcome != FLYING:
                break
            if mujoco is not None:
                mujoco.step(x, u1, u2, substeps)
            else:
                if gust is not None:
                    g = gust.advance()
                    mismatch[Mismatch.WIND_Y] = gp.wind_mps[0] + g[0]
                    mismatch[Mismatch.WIND_Z] = gp.wind_mps[1] + g[1]
                true_integrate(x, u1, u2, dt / substeps, substeps, true_plant, mismatch)
        else:  # the clock stopped at a non-finite true state or obstacle
            outcome, hit, hit_index = NON_FINITE_STOP
        run_log = log.finish()
        rows = run_log.length
        for name, values in extra.items():
            run_log.columns[name] = values[:rows].copy()
        return SensedResult(
            log=run_log,
            outcome=Outcome.of(int(outcome)),
            t_end=clock.k * dt,
            collided_with=hit_name(int(hit), int(hit_index)),
            engine="sensed",
            applied=applied[:rows].copy(),
        )

    def _margins(self, vehicle_cov: Array, vehicle_span: float,
                 tracker: ObstacleTracker | None, target: int | None, dt: float,
                 n_obs: int) -> Array:
        """The robust margin of every obstacle (:mod:`quadcbf.estimation.margin`): the
        estimates' position covariances predicted to the tick the command acts plus
        ``robust_margin_horizon_s``."""
        spec = self.sensing
        horizon = spec.robust_margin_horizon_s
        sigma_p = vehicle_position_covariance(vehicle_cov, vehicle_span + horizon,
                                              spec.process_noise_accel)
        variances = np.zeros(n_obs)
        if tracker is not None:
            ahead = ((target if target is not None else tracker.stamp) - tracker.stamp) * dt
            variances = obstacle_position_variances(tracker.cov[:n_obs],
                                                    max(ahead, 0.0) + horizon,
                                                    tracker.sigma_process)
        return robust_margins(spec.robust_margin_sigma, sigma_p, variances)

    @staticmethod
    def _obstacle_estimate(sensors: Sensors, tracker: ObstacleTracker | None, k: int,
                           target: int | None, dt: float, truth: Array) -> Array:
        table = truth.copy()
        if tracker is None:
            return table
        for stamp, seen, detected in sensors.detection_arrivals(k):
            tracker.predict_to(stamp)
            tracker.correct(seen, detected)
        est = tracker.extrapolate(target if target is not None else tracker.stamp)
        table[:, Obstacle.CENTRE_Y : Obstacle.CENTRE_Z + 1] = est[:, 0, :]
        table[:, Obstacle.VELOCITY_Y : Obstacle.VELOCITY_Z + 1] = est[:, 1, :]
        table[:, Obstacle.ACCEL_Y : Obstacle.ACCEL_Z + 1] = est[:, 2, :]
        return table

    @staticmethod
    def _extrapolate_raw(detection: tuple[int, Array], target: int | None, dt: float) -> Array:
        stamp, table = detection
        table = table.copy()
        if target is None or target <= stamp:
            return table
        span = (target - stamp) * dt
        for c, v, a in ((Obstacle.CENTRE_Y, Obstacle.VELOCITY_Y, Obstacle.ACCEL_Y),
                        (Obstacle.CENTRE_Z, Obstacle.VELOCITY_Z, Obstacle.ACCEL_Z)):
            table[:, c] += table[:, v] * span + 0.5 * table[:, a] * span * span
            table[:, v] += table[:, a] * span
        return table


class DisturbanceCompensation:
    """The controller's model with the estimated acceleration bias ``d`` (integral action).

    The plant the controller models is ``a = (u1/m) b(φ) - g e_z``; with the bias it is
    ``a = (u1/m) b(φ) - (g - d_z) e_z + d_y e_y``. The vertical part is exactly a change of
    gravity, so the controller is given ``g_eff = g - d̂_z`` (and the thrust polytope's
    ``a_z,max`` and ``|a|_max`` of :func:`~quadcbf.controllers.params.accel_limits` at that
    gravity): the position layer's answer ``a`` (barrier rows unchanged) is then the
    acceleration the true plant achieves, and a steady mass error leaves no altitude
    offset. ``d̂_y`` is estimated and logged but not compensated (the kernels' gravity is
    vertical). :meth:`restore` puts the controller's parameters back."""

    def __init__(self, controller: HierarchicalController) -> None:
        self.params = controller.params
        self.saved = controller.params.copy()
        self.max_tilt = controller.settings.position.max_tilt

    def apply(self, bias: Array) -> None:
        """Give the controller ``g_eff = g - d̂_z``."""
        saved = self.saved
        gravity = float(saved[Param.GRAVITY] - bias[1])
        self.params[Param.GRAVITY] = gravity
        self.params[Param.ACCEL_Z_MAX], self.params[Param.ACCEL_BOUND] = accel_limits(
            self.max_tilt, float(saved[Param.ROTOR_FORCE_MAX]), float(saved[Param.MASS]),
            gravity)

    def restore(self) -> None:
        """The controller's parameters as they were before the flight."""
        self.params[:] = self.saved


def _saturated(u: Array, plant: Array) -> Array:
    from quadcbf.kernels.plant import saturate

    u1, u2, _ = saturate(float(u[0]), float(u[1]), plant)
    return np.array([u1, u2])


def sensed_simulator(scenario: Scenario) -> SensedSimulator:
    """The sensed flight of a resolved scenario (its ``sensing:`` and ``plant:`` blocks)."""
    from quadcbf.scenarios.builder import build

    setup = build(scenario)
    return SensedSimulator(setup.simulator, scenario.sensing, scenario.plant, scenario.seed)


def run_sensed(
    scenario: Scenario,
    progress: Callable[[float], None] | None = None,
    obstacle_columns: bool = True,
) -> Any:
    """Fly ``scenario`` with its sensing and plant model and measure it on the truth: the
    :class:`quadcbf.runner.RunResult` of the flight (``engine == "sensed"``). Metrics add
    ``estimation_rms_m`` (vehicle position estimate vs truth) and ``mean_nees``.
    ``obstacle_columns``: as :func:`quadcbf.runner.run`'s."""
    from quadcbf.results.metrics import compute_metrics
    from quadcbf.runner import RunResult
    from quadcbf.runner import geometry_of
    from quadcbf.scenarios import resolve

    resolved = resolve(scenario)
    flight = sensed_simulator(resolved)
    flight.base.obstacle_columns = obstacle_columns
    sim = flight.run(resolved.start_state(), progress)
    # the flight's collision check measured the per-step clearance on this same truth
    metrics = compute_metrics(
        sim.log, geometry_of(resolved), str(sim.outcome), logged_clearance=True
    )
    metrics["collided_with"] = sim.collided_with or None
    metrics.update(estimation_metrics(sim.log))
    return RunResult(resolved, sim, metrics)


def estimation_metrics(log: RunLog) -> dict[str, float | None]:
    """RMS position error of what the controller was given against the truth at the time
    the estimate refers to (``est_t``: its stamp, or the tick it was predicted to), and the
    vehicle filter's mean NEES (``None`` without the filter)."""
    t = log["t"]
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    index = np.rint(log["est_t"] / dt).astype(int)
    ok = index < len(t)
    ey = log["est_y"][ok] - log["y"][index[ok]]
    ez = log["est_z"][ok] - log["z"][index[ok]]
    nees = log["nees"]
    finite = nees[np.isfinite(nees)]
    return {
        "estimation_rms_m": float(np.sqrt(np.mean(ey * ey + ez * ez))),
        "mean_nees": float(np.mean(finite)) if finite.size else None,
    }
