"""Issue 9: sensing, estimation, the true plant and the sensed flight.

Independent references: scipy's discrete Riccati solver for the Kalman gain, χ² bounds for
the filter's consistency, the kernel plant for the unmismatched true plant, the plain
``Simulator`` for a flight with perfect sensing, closed forms for drag and rotor lag.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import linalg
from scipy import stats

from quadcbf.estimation import ObstacleTracker
from quadcbf.estimation import predict
from quadcbf.estimation import update
from quadcbf.estimation.kalman import white_acceleration
from quadcbf.kernels import plant as rigid
from quadcbf.kernels import true_plant
from quadcbf.kernels.layout import MISMATCH_SIZE
from quadcbf.kernels.layout import TRUE_STATE_SIZE
from quadcbf.kernels.layout import Mismatch
from quadcbf.kernels.layout import Obstacle
from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.runner import run
from quadcbf.scenarios.loader import load_scenario
from quadcbf.scenarios.schema import PlantSpec
from quadcbf.scenarios.schema import Scenario
from quadcbf.scenarios.schema import SensingSpec
from quadcbf.sensed import run_sensed


def test_kalman_gain_converges_to_the_riccati_steady_state() -> None:
    dt, sigma_a, sigma_z = 0.01, 0.7, 0.05
    f, q = white_acceleration(dt, sigma_a)
    h = np.array([[1.0, 0.0]])
    r = np.array([[sigma_z**2]])
    x, p = np.zeros(2), np.eye(2)
    for _ in range(5000):
        x, p = predict(x, p, f, q)
        x, p, k = update(x, p, np.array([0.0]), h, r)
    # prior steady state from the DARE (the filter's dual problem), K = P Hᵀ (H P Hᵀ + R)⁻¹
    prior = linalg.solve_discrete_are(f.T, h.T, q, r)
    k_ss = prior @ h.T @ np.linalg.inv(h @ prior @ h.T + r)
    np.testing.assert_allclose(k, k_ss, rtol=1e-6)


def test_kalman_filter_is_consistent_on_a_seeded_linear_system() -> None:
    # truth simulated with the very process and measurement noise the filter assumes:
    # the time-averaged NEES must sit inside its two-sided 99 % χ² interval
    rng = np.random.default_rng(3)
    dt, sigma_a, sigma_z = 0.02, 1.0, 0.1
    f, q = white_acceleration(dt, sigma_a)
    g = np.array([0.5 * dt * dt, dt])
    h = np.array([[1.0, 0.0]])
    r = np.array([[sigma_z**2]])
    runs, steps = 40, 200
    nees = []
    for _ in range(runs):
        truth = np.array([0.0, 1.0])
        x, p = truth + rng.standard_normal(2) * [0.1, 0.1], np.diag([0.01, 0.01])
        for _ in range(steps):
            truth = f @ truth + g * sigma_a * rng.standard_normal()
            z = h @ truth + sigma_z * rng.standard_normal(1)
            x, p = predict(x, p, f, q)
            x, p, _ = update(x, p, z, h, r)
        e = truth - x
        nees.append(e @ np.linalg.solve(p, e))
    mean = float(np.mean(nees))
    lo, hi = stats.chi2.ppf([0.005, 0.995], 2 * runs) / runs
    assert lo <= mean <= hi


def test_wrong_noise_model_fails_the_consistency_test() -> None:
    # the same check catches a filter that believes the sensor is 10x better than it is
    rng = np.random.default_rng(4)
    dt, sigma_a, sigma_z = 0.02, 1.0, 0.1
    f, q = white_acceleration(dt, sigma_a)
    g = np.array([0.5 * dt * dt, dt])
    h = np.array([[1.0, 0.0]])
    runs = 40
    nees = []
    for _ in range(runs):
        truth = np.array([0.0, 1.0])
        x, p = truth.copy(), np.diag([0.01, 0.01])
        for _ in range(200):
            truth = f @ truth + g * sigma_a * rng.standard_normal()
            z = h @ truth + sigma_z * rng.standard_normal(1)
            x, p = predict(x, p, f, q)
            x, p, _ = update(x, p, z, h, np.array([[(0.1 * sigma_z) ** 2]]))
        e = truth - x
        nees.append(e @ np.linalg.solve(p, e))
    _, hi = stats.chi2.ppf([0.005, 0.995], 2 * runs) / runs
    assert float(np.mean(nees)) > hi


def test_tracker_estimates_an_unmeasured_constant_velocity() -> None:
    rng = np.random.default_rng(5)
    dt, every = 0.001, 33
    v = np.array([0.4, -1.5])
    tracker = ObstacleTracker("cv", np.array([[5.0, 5.0]]), 0.05, 0.5, dt)
    table = np.zeros((1, Obstacle.BOUND + 1))
    for k in range(every, 4000, every):
        o = np.array([5.0, 5.0]) + v * k * dt
        table[0, Obstacle.CENTRE_Y : Obstacle.CENTRE_Z + 1] = o + 0.05 * rng.standard_normal(2)
        seen = rng.random(1) >= 0.2  # 20 % dropouts
        tracker.predict_to(k)
        tracker.correct(seen, table)
    est = tracker.extrapolate(4000)
    np.testing.assert_allclose(est[0, 1], v, atol=0.1)
    np.testing.assert_allclose(est[0, 0], np.array([5.0, 5.0]) + v * 4.0, atol=0.05)


def test_true_plant_without_mismatch_is_the_kernel_plant_bit_for_bit() -> None:
    plant = PlanarQuadrotor().packed
    mismatch = np.zeros(MISMATCH_SIZE)
    x = np.zeros(TRUE_STATE_SIZE)
    x[:6] = [1.0, 0.2, 2.0, -0.1, 0.05, 0.3]
    ref = x[:6].copy()
    for k in range(200):
        u1, u2 = 3.0 + 0.01 * k, 1e-4 * np.sin(k)
        true_plant.integrate(x, u1, u2, 0.001, 2, plant, mismatch)
        rigid.integrate(ref, u1, u2, 0.001, 2, plant)
    assert np.array_equal(x[:6], ref)


def test_rotor_lag_and_drag_follow_their_closed_forms() -> None:
    plant = PlanarQuadrotor().packed
    m, g = plant[0], plant[3]
    mismatch = np.zeros(MISMATCH_SIZE)
    mismatch[Mismatch.MOTOR_TIME_CONSTANT] = 0.03
    x = np.zeros(TRUE_STATE_SIZE)
    x[2] = 5.0
    # rotors start at 0 N, commanded to hover: F(t) = F_h (1 - e^{-t/τ}) per rotor
    for _ in range(100):
        true_plant.integrate(x, m * g, 0.0, 0.001, 1, plant, mismatch)
    np.testing.assert_allclose(x[6:], 0.5 * m * g * (1 - np.exp(-0.1 / 0.03)), rtol=1e-7)
    # hover thrust, drag c against a wind w: v_y(t) = w (1 - e^{-c t / m})
    mismatch[:] = 0.0
    mismatch[Mismatch.DRAG] = 0.1
    mismatch[Mismatch.WIND_Y] = 2.0
    x = np.zeros(TRUE_STATE_SIZE)
    for _ in range(1000):
        true_plant.integrate(x, m * g, 0.0, 0.001, 1, plant, mismatch)
    np.testing.assert_allclose(x[1], 2.0 * (1 - np.exp(-0.1 * 1.0 / m)), rtol=1e-7)


def _with(scenario: Scenario, **update: object) -> Scenario:
    return scenario.model_copy(update=update)


def test_empty_blocks_fly_the_plain_flight_bit_for_bit() -> None:
    s = load_scenario("crossing")
    plain = run(s, engine="python")
    sensed = run_sensed(_with(s, sensing=SensingSpec(), plant=PlantSpec()))
    assert sensed.simulation.outcome == plain.simulation.outcome
    for column in ("t", "y", "vy", "z", "vz", "phi", "omega", "u1", "u2", "obs_y", "h_obstacle"):
        assert np.array_equal(plain.log[column], sensed.log[column], equal_nan=True), column


def test_sensed_flight_is_deterministic_and_seeded() -> None:
    s = _with(load_scenario("crossing"), duration=3.0,
              sensing=SensingSpec(position_noise_m=0.01, velocity_noise_mps=0.02, latency_s=0.02,
                                  obstacle_position_noise_m=0.05, obstacle_rate_hz=30.0,
                                  dropout=0.1),
              plant=PlantSpec(mass_error=0.1, motor_time_constant_s=0.02, drag_coefficient=0.05,
                              gust_mps=0.5))
    a, b = run_sensed(s), run_sensed(s)
    c = run_sensed(_with(s, seed=1))
    for column in ("y", "z", "phi", "est_y", "est_obs_vy", "rotor_left"):
        assert np.array_equal(a.log[column], b.log[column], equal_nan=True)
    assert not np.array_equal(a.log["est_y"], c.log["est_y"])


def test_filter_is_consistent_in_closed_loop() -> None:
    # seeded flights on the nominal plant: NEES of the vehicle filter sampled every 0.25 s
    # over 4 seeds is inside its 99.9 % χ² interval (process noise set near the truth's,
    # which here is only the model's linearisation: the model is exact)
    samples = []
    for seed in range(4):
        s = _with(load_scenario("tuned"), seed=seed, duration=4.0, stop_at_goal=False,
                  sensing=SensingSpec(position_noise_m=0.01, velocity_noise_mps=0.02,
                                      roll_noise_rad=0.005, roll_rate_noise_radps=0.05,
                                      latency_s=0.01, estimator="kalman"))
        nees = run_sensed(s).log["nees"]
        samples.extend(nees[250::250][np.isfinite(nees[250::250])])
    n = len(samples)
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], 6 * n) / n
    assert lo <= float(np.mean(samples)) <= hi, (float(np.mean(samples)), lo, hi)


def test_latency_compensation_keeps_the_roll_loop_stable() -> None:
    s = _with(load_scenario("crossing"),
              sensing=SensingSpec(position_noise_m=0.01, velocity_noise_mps=0.02, latency_s=0.05))
    compensated = run_sensed(s)
    assert compensated.simulation.outcome == "goal_reached"
    assert compensated.metrics["max_abs_roll"] < s.controller.attitude.max_tilt
    raw = run_sensed(_with(s, sensing=s.sensing.model_copy(update={"compensate_latency": False})))
    assert raw.simulation.outcome != "goal_reached"


def test_wind_without_drag_is_refused() -> None:
    with pytest.raises(ValueError, match="drag"):
        PlantSpec(wind_mps=(1.0, 0.0))
