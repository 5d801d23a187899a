"""Issue 9: measurement-robust barrier margins and the acceleration-bias estimate.

Independent references: numpy's eigen-solver and Monte-Carlo sampling for the margin's
covariance, the offset curve of an ellipse for its inflation, the controller's logged
barrier values for the margin reaching the kernels, the true geometry for the clearance,
the applied thrust and the true mass for the bias.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadcbf.estimation.margin import inflate
from quadcbf.estimation.margin import largest_eigenvalue
from quadcbf.estimation.margin import obstacle_position_variance
from quadcbf.estimation.margin import robust_margins
from quadcbf.estimation.margin import vehicle_position_covariance
from quadcbf.kernels.layout import OBSTACLE_COLUMNS
from quadcbf.kernels.layout import Obstacle
from quadcbf.kernels.layout import Shape
from quadcbf.scenarios.loader import load_scenario
from quadcbf.scenarios.schema import PlantSpec
from quadcbf.scenarios.schema import Scenario
from quadcbf.scenarios.schema import SensingSpec
from quadcbf.sensed import run_sensed


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.standard_normal((n, n))
    return a @ a.T * 1e-3 + 1e-4 * np.eye(n)


SAMPLES = 400_000


def _sampled_errors(seed: int, size: int, sigma: float,
                    axes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A seeded random covariance, ``SAMPLES`` draws of an error with it and as many of a
    zero-mean process noise of σ ``sigma`` on ``axes`` axes."""
    rng = np.random.default_rng(seed)
    cov = _spd(rng, size)
    errors = rng.multivariate_normal(np.zeros(size), cov, SAMPLES)
    return cov, errors, sigma * rng.standard_normal((SAMPLES, axes))


def test_margin_is_k_sqrt_of_the_largest_eigenvalue() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        vehicle = _spd(rng, 2)
        variances = rng.uniform(0.0, 0.01, 5)
        k = float(rng.uniform(0.5, 4.0))
        expected = [k * math.sqrt(np.linalg.eigvalsh(vehicle + s * np.eye(2)).max())
                    for s in variances]
        np.testing.assert_allclose(robust_margins(k, vehicle, variances), expected, rtol=1e-12)
        assert largest_eigenvalue(vehicle) == pytest.approx(np.linalg.eigvalsh(vehicle).max())


@pytest.mark.parametrize("size", [6, 8])
def test_vehicle_covariance_matches_sampled_predictions(size: int) -> None:
    # samples of the estimate's error carried τ ahead, p + v τ (+ d τ²/2), plus a constant
    # white acceleration over τ: their sample covariance is the function's
    span, sigma_a = 0.3, 1.5
    p, errors, accel = _sampled_errors(1, size, sigma_a, 2)
    pos = errors[:, [0, 2]] + span * errors[:, [1, 3]] + 0.5 * span**2 * accel
    if size == 8:
        pos += 0.5 * span**2 * errors[:, 6:8]
    np.testing.assert_allclose(vehicle_position_covariance(p, span, sigma_a), np.cov(pos.T),
                               rtol=0.02, atol=2e-6)


@pytest.mark.parametrize("order", [2, 3])
def test_obstacle_variance_matches_sampled_predictions(order: int) -> None:
    span, sigma = 0.25, 2.0
    cov, e, noise_axes = _sampled_errors(2, order, sigma, 1)
    noise = noise_axes[:, 0]
    if order == 2:  # constant white acceleration over the span
        pos = e[:, 0] + span * e[:, 1] + 0.5 * span**2 * noise
    else:  # constant white jerk over the span
        pos = e[:, 0] + span * e[:, 1] + 0.5 * span**2 * e[:, 2] + span**3 / 6.0 * noise
    assert obstacle_position_variance(cov, span, sigma) == pytest.approx(np.var(pos), rel=0.02)


def test_inflated_ellipse_holds_the_offset_curve_and_a_disc_grows_exactly() -> None:
    table = np.zeros((2, OBSTACLE_COLUMNS))
    table[0, [Obstacle.SHAPE, Obstacle.SIZE_A, Obstacle.BOUND]] = (Shape.DISC.value, 0.5, 0.5)
    table[1, [Obstacle.SHAPE, Obstacle.SIZE_A, Obstacle.SIZE_B, Obstacle.ANGLE,
              Obstacle.BOUND]] = (Shape.ELLIPSE.value, 1.2, 0.3, 0.4, 1.2)
    margin = 0.2
    out = inflate(table, np.array([margin, margin]))
    assert out[0, Obstacle.SIZE_A] == 0.7 and out[0, Obstacle.BOUND] == 0.7
    # points at distance `margin` from the ellipse along its outward normals (own frame)
    a, b = 1.2, 0.3
    th = np.linspace(0.0, 2.0 * np.pi, 2000)
    py, pz = a * np.cos(th), b * np.sin(th)
    ny, nz = py / a**2, pz / b**2
    norm = np.hypot(ny, nz)
    qy, qz = py + margin * ny / norm, pz + margin * nz / norm
    big_a, big_b = out[1, Obstacle.SIZE_A], out[1, Obstacle.SIZE_B]
    assert np.all((qy / big_a) ** 2 + (qz / big_b) ** 2 <= 1.0 + 1e-12)
    assert out[1, Obstacle.BOUND] >= max(big_a, big_b)
    assert np.array_equal(inflate(table, np.zeros(2)), table)


# a vehicle that skims a disc: an aggressive barrier and no safety margin (perfect sensing
# clears it by 1.7 cm); noisy sensing: 5 cm / 10 cm/s state, 15 cm detections at 10 Hz
# with 30 % dropouts
SKIM = Scenario.model_validate({
    "name": "skim", "start": [1.5, 5.0], "goal": [4.0, 5.0], "duration": 8.0,
    "reference": {"kind": "line", "speed": 1.0},
    "obstacles": [{"radius": 0.4, "position": [2.7, 5.25]}],
    "controller": {"position": {"safety_margin": 0.0, "cbf": {"alpha": 36.0, "beta": 12.0}}},
})
NOISY = {"position_noise_m": 0.05, "velocity_noise_mps": 0.1, "obstacle_position_noise_m": 0.15,
         "obstacle_rate_hz": 10.0, "dropout": 0.3}


def test_margin_keeps_true_clearance_where_the_plain_barrier_collides() -> None:
    plain = run_sensed(SKIM.model_copy(update={"seed": 1, "sensing": SensingSpec(**NOISY)}))
    assert plain.metrics["outcome"] == "collision"
    assert plain.metrics["min_clearance_m"] < 0.0
    robust = run_sensed(SKIM.model_copy(update={
        "seed": 1, "sensing": SensingSpec(**NOISY, robust_margin_sigma=3.0)}))
    assert robust.metrics["outcome"] != "collision"
    assert robust.metrics["min_clearance_m"] >= 0.0


def test_margin_reaches_the_kernels_through_the_obstacle_size() -> None:
    # the controller's logged barrier value of the disc is |p̂ - ô|² - (r + inflation + m)²
    # with the logged estimates and margin
    s = SKIM.model_copy(update={"seed": 0, "duration": 1.0,
                                "sensing": SensingSpec(**NOISY, robust_margin_sigma=2.0)})
    log = run_sensed(s).log
    margin = log["robust_margin"][:, 0]
    assert np.all(margin > 0.0)
    radius = 0.4 + s.vehicle.collision_radius + s.controller.position.safety_margin + margin
    d2 = (log["est_y"] - log["est_obs_y"][:, 0]) ** 2 + (log["est_z"] - log["est_obs_z"][:, 0]) ** 2
    np.testing.assert_allclose(log["h_obstacle"][:, 0], d2 - radius**2, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("error", [0.2, -0.2])
def test_bias_estimate_gives_integral_action_against_a_mass_error(error: float) -> None:
    s = load_scenario("tuned").model_copy(update={
        "sensing": SensingSpec(estimate_disturbance=True), "plant": PlantSpec(mass_error=error)})
    result = run_sensed(s)
    assert result.metrics["outcome"] == "goal_reached"
    # the estimated bias is the true one: d_z = (u1 cos φ)(1/m_true - 1/m) at the end
    log = result.log
    mass = s.vehicle.mass
    true_bias = log["u1"][-1] * math.cos(log["phi"][-1]) * (1.0 / (mass * (1 + error)) - 1.0 / mass)
    assert log["est_dz"][-1] == pytest.approx(true_bias, abs=0.05)


def test_without_the_bias_estimate_a_mass_error_misses_the_goal() -> None:
    s = load_scenario("tuned").model_copy(update={"plant": PlantSpec(mass_error=0.2)})
    assert run_sensed(s).metrics["outcome"] == "time_limit"


def test_bias_estimate_needs_the_filter() -> None:
    with pytest.raises(ValueError, match="estimate_disturbance"):
        SensingSpec(estimate_disturbance=True, estimator="none")


def test_margin_and_bias_flights_are_deterministic() -> None:
    s = SKIM.model_copy(update={"seed": 2, "duration": 1.0, "sensing": SensingSpec(
        **NOISY, robust_margin_sigma=2.0, robust_margin_horizon_s=0.1, estimate_disturbance=True)})
    a, b = run_sensed(s).log, run_sensed(s).log
    for column in ("y", "z", "u1", "robust_margin", "est_dz"):
        assert np.array_equal(a[column], b[column], equal_nan=True), column
