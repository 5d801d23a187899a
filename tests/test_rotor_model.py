"""Issue 9: the controller's rotor model (``sensing.model_motor_time_constant_s``).

Independent references: scipy's ODE solver at tight tolerances for the first-order lag,
the true plant's own rotor states (``kernels.true_plant``, RK4 on ``Ḟ = (c − F)/τ``), and
the simulated truth for the latency prediction.
"""

from __future__ import annotations

import math

import numpy as np
import pydantic
import pytest
from scipy.integrate import solve_ivp

from quadcbf.estimation.actuator import RotorLagModel
from quadcbf.kernels import true_plant
from quadcbf.kernels.layout import MISMATCH_SIZE
from quadcbf.kernels.layout import TRUE_STATE_SIZE
from quadcbf.kernels.layout import Mismatch
from quadcbf.kernels.layout import PlantParam
from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.scenarios.loader import load_scenario
from quadcbf.scenarios.schema import PlantSpec
from quadcbf.scenarios.schema import SensingSpec
from quadcbf.sensed import run_sensed


def _commands(ticks: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    sent = np.empty((ticks, 2))
    sent[:, 0] = 2.9 + rng.uniform(-1.0, 1.0, ticks)
    sent[:, 1] = rng.uniform(-0.01, 0.01, ticks)
    return sent


def test_tick_means_and_ends_match_a_tight_ode_solution() -> None:
    tau, dt, ticks = 0.03, 0.001, 40
    sent = _commands(ticks)
    initial = np.array([2.5, 0.004])
    model = RotorLagModel(tau, dt, sent, initial)
    delivered = model.extend_to(ticks)
    # the lag with its integral as a third and fourth state, tick by tick
    force = initial.copy()
    for k in range(ticks):
        command = sent[k]

        def rhs(_t: float, y: np.ndarray, c: np.ndarray = command) -> np.ndarray:
            return np.concatenate([(c - y[:2]) / tau, y[:2]])

        solution = solve_ivp(rhs, (0.0, dt), np.concatenate([force, [0.0, 0.0]]),
                             rtol=1e-12, atol=1e-14, method="DOP853")
        end = solution.y[:, -1]
        np.testing.assert_allclose(delivered[k], end[2:] / dt, rtol=1e-9, atol=1e-12)
        force = end[:2]
    np.testing.assert_allclose(model.force, force, rtol=1e-9, atol=1e-12)
    assert model.ticks == ticks


def test_it_tracks_the_true_plants_rotors() -> None:
    plant = PlanarQuadrotor().packed
    arm = plant[PlantParam.ARM]
    mismatch = np.zeros(MISMATCH_SIZE)
    mismatch[Mismatch.MOTOR_TIME_CONSTANT] = 0.03
    ticks, dt = 200, 0.001
    sent = _commands(ticks, seed=5)
    x = np.zeros(TRUE_STATE_SIZE)
    x[2] = 5.0
    x[6:] = 0.5 * sent[0, 0]
    model = RotorLagModel(0.03, dt, sent, np.array([sent[0, 0], 0.0]))
    for k in range(ticks):
        true_plant.integrate(x, sent[k, 0], sent[k, 1], dt, 1, plant, mismatch)
        model.extend_to(k + 1)
        left, right = x[6], x[7]
        np.testing.assert_allclose(model.force, [left + right, arm * (right - left)],
                                   rtol=1e-7, atol=1e-10)


def test_instant_rotors_deliver_what_is_sent() -> None:
    sent = _commands(10)
    model = RotorLagModel(0.0, 0.001, sent, sent[0])
    assert model.extend_to(7) is sent
    assert model.ticks == 7


@pytest.mark.parametrize("value", [-0.01, math.nan, math.inf, 2.0])
def test_bad_time_constants_are_refused_by_the_schema(value: float) -> None:
    with pytest.raises(pydantic.ValidationError, match="model_motor_time_constant_s"):
        SensingSpec(model_motor_time_constant_s=value)


@pytest.mark.parametrize("value", [-0.01, math.nan, math.inf])
def test_bad_time_constants_are_refused_by_the_model(value: float) -> None:
    with pytest.raises(ValueError, match="time_constant"):
        RotorLagModel(value, 0.001, np.zeros((2, 2)), np.zeros(2))


def _prediction_error(model_tau: float) -> float:
    """RMS of the latency-predicted roll rate against the true one at the tick it refers
    to (30 ms motors, 20 + 10 ms latency, no noise: the estimate is the delayed truth
    carried forward)."""
    s = load_scenario("tuned").model_copy(update=dict(
        duration=1.5,
        sensing=SensingSpec(latency_s=0.02, actuation_latency_s=0.01,
                            model_motor_time_constant_s=model_tau),
        plant=PlantSpec(motor_time_constant_s=0.03)))
    log = run_sensed(s).log
    dt = 1.0 / s.rates.attitude
    at = np.round(np.asarray(log["est_t"]) / dt).astype(int)
    inside = at < len(log["t"])
    error = np.asarray(log["est_omega"])[inside] - np.asarray(log["omega"])[at[inside]]
    return float(np.sqrt(np.mean(error**2)))


def test_with_the_rotor_model_the_latency_prediction_is_the_truth() -> None:
    # without it the prediction assumes each command's torque acts at once
    assert _prediction_error(0.0) > 0.1
    assert _prediction_error(0.03) < 1e-5
