"""Issue 8: the lag-aware position barriers (``controller.position.lag_compensation``).

Checked against independent computations: the equivalent delay of sampled responses with a
known area; the attitude loop's measured delay against the same loop flown step by step
from Python (the controller's ``step`` and the NumPy plant); the predicted state and
obstacle against a numerical integration of their motions (scipy); the predicted rows
against this file's own disc and wall barrier formulas (docs/maths.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from quadcbf.controllers import HierarchicalController
from quadcbf.controllers.params import LAG_STEP_DURATION
from quadcbf.controllers.params import LAG_STEP_FRACTION
from quadcbf.kernels import lag
from quadcbf.kernels.barriers import barrier_rows
from quadcbf.kernels.layout import MEMORY_SIZE
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Param
from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.runner import run
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios.builder import make_arena
from quadcbf.scenarios.builder import make_reference
from quadcbf.world.obstacles import ObstacleSnapshot

REACTIVE = "planner.kind=none"  # the paper's reactive controller (the default plans)

PREDICTIVE = "controller.position.lag_compensation=predictive"


def controller(*overrides: str, walls: bool = True) -> HierarchicalController:
    scenario = load_scenario("tuned", [REACTIVE, PREDICTIVE, *overrides])
    arena = make_arena(scenario) if walls else None
    return HierarchicalController(scenario.controller, scenario.vehicle,
                                  make_reference(scenario), arena, scenario.rates)


def test_equivalent_delay_of_known_responses() -> None:
    dt = 1e-4
    t = np.arange(0.0, 2.0, dt)
    for tau in (0.02, 0.09):
        first_order = 1.0 - np.exp(-(t + dt) / tau)  # sampled at the end of each period
        assert abs(lag.equivalent_delay(first_order, dt) - tau) < 2 * dt
        dead = (t >= tau).astype(float)
        assert abs(lag.equivalent_delay(dead, dt) - tau) < 2 * dt


def test_measured_delay_is_the_attitude_loop_flown_from_python() -> None:
    ctrl = controller(walls=False)  # the measurement flies without walls, from x = 0
    scenario = load_scenario("tuned", [REACTIVE])
    plant = PlanarQuadrotor(scenario.vehicle)
    dt = 1.0 / scenario.rates.attitude
    step = LAG_STEP_FRACTION * math.tan(scenario.controller.position.max_tilt) * 9.81
    ctrl.memory[Memory.ACCEL_Y], ctrl.memory[Memory.ACCEL_Z] = step, 0.0
    x = np.zeros(6)
    none = ObstacleSnapshot(position=np.zeros((0, 2)), velocity=np.zeros((0, 2)),
                            acceleration=np.zeros((0, 2)), radius=np.zeros(0))
    response = []
    for k in range(round(LAG_STEP_DURATION / dt)):
        command = ctrl.step(k * dt, x, none, part="attitude")
        u, _ = plant.saturate(command.u)
        response.append(-(u[0] / scenario.vehicle.mass) * math.sin(x[4]) / step)
        x = plant.step(x, u, dt)
    y = np.asarray(response)
    tau = float(np.sum(1.0 - y / y[-1]) * dt)
    assert abs(ctrl.params[Param.LAG_TIME] - tau) < 1e-9
    rise = np.arange(y.size)[y >= 1.0 - math.exp(-1.0)][0] * dt
    assert 0.0 < tau < rise  # the overshoot makes the delay shorter than the 63 % time


def test_prediction_is_the_integrated_motion() -> None:
    rng = np.random.default_rng(8)
    params = controller().params.copy()
    params[Param.LAG_TIME] = 0.11
    memory = np.zeros(MEMORY_SIZE)
    memory[Memory.U1] = 3.9
    for _ in range(5):
        x = np.concatenate([rng.uniform(-2, 2, 5), [0.0]])
        table = np.zeros((2, 11))
        table[:, :6] = rng.uniform(-2, 2, (2, 6))
        x_out, table_out = np.empty(6), np.empty_like(table)
        lag.predict(x, table, params, memory, x_out, table_out)
        phi = x[4]
        a = memory[Memory.U1] / params[Param.MASS] * np.array([-math.sin(phi), math.cos(phi)])
        a[1] -= params[Param.GRAVITY]

        def motion(_t: float, s: np.ndarray, acc: np.ndarray) -> np.ndarray:
            return np.array([s[2], s[3], acc[0], acc[1]])

        def ahead(p: np.ndarray, v: np.ndarray, acc: np.ndarray) -> np.ndarray:
            sol = solve_ivp(motion, (0.0, 0.11), np.concatenate([p, v]), args=(acc,),
                            rtol=1e-12, atol=1e-12)
            return sol.y[:, -1]

        s = ahead(x[[0, 2]], x[[1, 3]], a)
        np.testing.assert_allclose(x_out[[0, 2, 1, 3]], s, atol=1e-9)
        np.testing.assert_array_equal(x_out[4:], x[4:])
        for j in range(2):
            o = ahead(table[j, 0:2], table[j, 2:4], table[j, 4:6])
            np.testing.assert_allclose(table_out[j, :4], o, atol=1e-9)
            np.testing.assert_array_equal(table_out[j, 4:], table[j, 4:])


def test_predicted_rows_are_the_barriers_of_the_predicted_state() -> None:
    """The rows the position layer imposes are the disc and wall HOCBF rows of the state
    and obstacle τ ahead, by this file's own formulas."""
    ctrl = controller()
    tau = ctrl.params[Param.LAG_TIME]
    alpha, beta = ctrl.params[Param.CBF_ALPHA], ctrl.params[Param.CBF_BETA]
    inflation = ctrl.params[Param.INFLATION]
    x = np.array([5.0, 1.2, 5.0, -0.4, 0.15, 0.3])
    centre, velocity, accel, radius = (np.array([6.0, 5.4]), np.array([-1.0, 0.2]),
                                       np.array([0.3, -0.4]), 0.4)
    snap = ObstacleSnapshot(position=centre[None], velocity=velocity[None],
                            acceleration=accel[None], radius=np.array([radius]))
    u1 = 3.6
    ctrl.memory[Memory.U1] = u1
    ctrl.step(0.0, x, snap, part="position")
    # the layer's rows, captured from the kernel at the state it was given
    r = ctrl.regions
    a_r = u1 / 0.3 * np.array([-math.sin(x[4]), math.cos(x[4])]) - np.array([0.0, 9.81])
    p = x[[0, 2]] + x[[1, 3]] * tau + 0.5 * a_r * tau**2
    v = x[[1, 3]] + a_r * tau
    o = centre + velocity * tau + 0.5 * accel * tau**2
    ov = velocity + accel * tau
    d, w = p - o, v - ov
    R = radius + inflation
    h = d @ d - R**2
    c = 2 * d @ accel - 2 * w @ w - beta * 2 * d @ w - alpha * h
    x_ahead, table = np.empty(6), np.empty_like(snap.table)
    lag.predict(x, snap.table, ctrl.params, ctrl.memory, x_ahead, table)
    G, cc, hh = np.zeros((5, 2)), np.zeros(5), np.zeros(5)
    keep = np.zeros(5, dtype=np.int64)
    barrier_rows(x_ahead, table, ctrl.params, ctrl.flags, 1e9, G, cc, hh, keep)
    np.testing.assert_allclose(G[0], 2 * d, rtol=1e-12)
    np.testing.assert_allclose([cc[0], hh[0]], [c, h], rtol=1e-12)
    ground = p[1] - 0.0 - inflation
    np.testing.assert_allclose(cc[1 + 2], -beta * v[1] - alpha * ground, rtol=1e-12)
    # and the attitude layer and the log keep the rows of the state itself
    assert r.rows_h[0] == (x[0] - centre[0]) ** 2 + (x[2] - centre[1]) ** 2 - R**2


@pytest.mark.parametrize("seed", [1023, 1027])
def test_flights_that_dip_below_the_margin_keep_it_with_the_compensation(seed: int) -> None:
    """Two of the safety campaign's dynamic15 fields (40 s, default gains): without the
    compensation the vehicle's true clearance falls below the 5 cm margin (seed 1023 touches
    obstacle 14, seed 1027 rides at 1.4 cm), with it the flight keeps the margin and reaches
    the goal. Measured on the true geometry (metrics), not on the barrier values. The backup
    is the brake, so the compensation's effect is seen alone."""
    flown = {}
    for mode in ("none", "predictive"):
        scenario = load_scenario("dynamic15", [REACTIVE, f"seed={seed}",
                                               f"controller.position.lag_compensation={mode}",
                                               "controller.position.backup=brake"])
        flown[mode] = run(scenario, engine="compiled").metrics
    margin = load_scenario("dynamic15", [REACTIVE]).controller.position.safety_margin
    assert flown["none"]["min_clearance_all_m"] < margin
    assert flown["predictive"]["min_clearance_all_m"] >= margin
    assert flown["predictive"]["goal_reached"]
    assert flown["predictive"]["position_emergency"] == 0
