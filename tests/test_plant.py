"""The plant (paper §II-A), its rotor limits and its integration (the kernels of
:mod:`quadcbf.kernels.plant` behind :class:`PlanarQuadrotor`), checked against closed
forms, an independent high-order integrator (scipy's DOP853), a hand-written RK4 and a
hand-written closed loop."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from quadcbf.controllers import HierarchicalController
from quadcbf.controllers import SetPoint
from quadcbf.errors import QuadcbfError
from quadcbf.kernels import plant as plant_kernels
from quadcbf.kernels.layout import PlantParam
from quadcbf.model import PlanarQuadrotor
from quadcbf.settings import ControllerSettings
from quadcbf.settings import Rates
from quadcbf.settings import VehicleParams
from quadcbf.simulator import GoalTest
from quadcbf.simulator import Outcome
from quadcbf.simulator import Simulator
from quadcbf.world import Arena
from quadcbf.world import ConstantVelocity
from quadcbf.world import Obstacle
from quadcbf.world import ObstacleField
from quadcbf.world import ObstacleSnapshot
from quadcbf.world import Sinusoid
from quadcbf.world import Static

DT = 1e-3  # the default attitude/plant period
VEHICLES = [
    VehicleParams(),
    VehicleParams(mass=1.2, inertia=4e-3, arm_length=0.25, gravity=9.80665, thrust_to_weight=1.8),
    VehicleParams(mass=0.05, inertia=2e-6, arm_length=0.04, thrust_to_weight=None),
]


def reference_dynamics(x: np.ndarray, u: np.ndarray, p: VehicleParams) -> np.ndarray:
    """Eqs. 1-3 of the paper, written out independently of the package."""
    _y, vy, _z, vz, phi, om = x
    u1, u2 = u
    return np.array(
        [
            vy,
            -u1 * np.sin(phi) / p.mass,
            vz,
            u1 * np.cos(phi) / p.mass - p.gravity,
            om,
            u2 / p.inertia,
        ]
    )


def solve_tick(plant: PlanarQuadrotor, x: np.ndarray, u: np.ndarray, t0: float, t1: float):
    """The exact flow over one tick with ``u`` held, to DOP853's 1e-12 tolerance (of the
    paper's equations as written here, not of the package's dynamics)."""
    sol = solve_ivp(
        lambda _t, s: reference_dynamics(s, u, plant.params),
        (t0, t1),
        x,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
    )
    assert sol.success, sol.message
    return sol.y[:, -1]


# ----------------------------------------------------------------------------------------
# dynamics and closed-form flights


@pytest.mark.parametrize("params", VEHICLES)
def test_dynamics_match_the_paper_equations(params: VehicleParams) -> None:
    rng = np.random.default_rng(11)
    plant = PlanarQuadrotor(params)
    for _ in range(200):
        x = rng.normal(0.0, 3.0, 6)
        u = np.array([rng.uniform(0.0, 3.0) * params.mass * params.gravity, rng.normal(0, 0.1)])
        np.testing.assert_allclose(
            plant.dynamics(x, u), reference_dynamics(x, u, params), rtol=1e-13, atol=1e-13
        )


@pytest.mark.parametrize("params", VEHICLES)
def test_hover_holds(params: VehicleParams) -> None:
    plant = PlanarQuadrotor(params)
    assert plant.hover_thrust == pytest.approx(params.mass * params.gravity, rel=1e-15)
    x0 = np.array([3.2, 0.0, 4.7, 0.0, 0.0, 0.0])
    u = np.array([params.mass * params.gravity, 0.0])
    x = x0.copy()
    for _ in range(1000):  # 1 s at 1 kHz
        x = plant.step(x, u, DT)
    assert np.max(np.abs(x - x0)) <= 1e-12


@pytest.mark.parametrize("params", VEHICLES)
def test_free_fall_is_a_parabola(params: VehicleParams) -> None:
    # With u = 0 the flow is a polynomial of degree 2 in t: RK4 reproduces it exactly
    # (up to rounding), for any initial velocity, roll and roll rate.
    rng = np.random.default_rng(5)
    plant = PlanarQuadrotor(params)
    g = params.gravity
    for _ in range(3):
        y0, z0 = rng.uniform(1, 9), rng.uniform(5, 9)
        x0 = np.array([y0, rng.normal(), z0, rng.normal(), rng.normal(), rng.normal()])
        x = x0.copy()
        for k in range(1, 1001):
            x = plant.step(x, np.zeros(2), DT)
            if k % 250 == 0:
                t = k * DT
                expected = np.array(
                    [
                        x0[0] + x0[1] * t,
                        x0[1],
                        x0[2] + x0[3] * t - 0.5 * g * t * t,
                        x0[3] - g * t,
                        x0[4] + x0[5] * t,
                        x0[5],
                    ]
                )
                np.testing.assert_allclose(x, expected, rtol=0, atol=1e-11)


@pytest.mark.parametrize("params", VEHICLES)
def test_pure_roll_moment_gives_exact_quadratic_roll(params: VehicleParams) -> None:
    # u1 = 0, u2 constant: φ(t) = φ0 + ω0 t + u2 t²/(2 Ixx), translation is a free fall.
    plant = PlanarQuadrotor(params)
    u2 = 0.3 * params.inertia  # 0.3 rad/s²
    x0 = np.array([5.0, 0.2, 5.0, -0.1, 0.1, -0.4])
    x = x0.copy()
    for _ in range(500):
        x = plant.step(x, np.array([0.0, u2]), DT)
    t = 0.5
    assert x[4] == pytest.approx(x0[4] + x0[5] * t + 0.5 * 0.3 * t * t, abs=1e-12)
    assert x[5] == pytest.approx(x0[5] + 0.3 * t, abs=1e-12)
    assert x[2] == pytest.approx(x0[2] + x0[3] * t - 0.5 * params.gravity * t * t, abs=1e-11)


def test_rk4_is_fourth_order() -> None:
    # Tilted constant thrust with a constant roll moment: φ is quadratic in t, so y and z
    # are not polynomials and RK4's global error must fall by ~2⁴ when the step halves.
    params = VehicleParams()
    plant = PlanarQuadrotor(params)
    x0 = np.array([5.0, 0.0, 5.0, 0.0, 0.2, 1.0])
    u = np.array([1.3 * params.mass * params.gravity, 2.0 * params.inertia])
    T = 1.0
    exact = solve_tick(plant, x0, u, 0.0, T)
    errors = []
    for n in (50, 100, 200):
        x = x0.copy()
        for _ in range(n):
            x = plant.step(x, u, T / n)
        errors.append(np.max(np.abs(x - exact)))
    for coarse, fine in itertools.pairwise(errors):
        assert 12.0 < coarse / fine < 20.0


@pytest.mark.parametrize("params", VEHICLES)
def test_one_step_is_classical_rk4(params: VehicleParams) -> None:
    # the kernel's step against RK4 written out here on the paper's equations
    rng = np.random.default_rng(12)
    plant = PlanarQuadrotor(params)
    own = OwnPlant(params)
    mg = params.mass * params.gravity
    for _ in range(100):
        x = rng.normal(0.0, 2.0, 6)
        u = np.array([rng.uniform(0.0, 3.0) * mg, rng.normal(0, 0.3) * mg * params.arm_length])
        h = float(rng.uniform(1e-4, 2e-2))
        want = own.advance(x, u, h)
        np.testing.assert_allclose(plant.step(x, u, h), want, rtol=1e-13,
                                   atol=1e-13 * (1 + np.abs(want).max()))


def test_substeps_are_repeated_steps_and_converge_to_the_flow() -> None:
    params = VehicleParams()
    plant = PlanarQuadrotor(params)
    x0 = np.array([5.0, 0.3, 5.0, -0.2, 0.2, 1.0])
    u = np.array([1.3 * params.mass * params.gravity, 2.0 * params.inertia])
    T = 0.5
    for n in (1, 3, 10):
        x = x0.copy()
        for _ in range(n):
            x = plant.step(x, u, T / n)
        # the same arithmetic: bit for bit
        np.testing.assert_array_equal(plant.step(x0, u, T, substeps=n), x)
        # the kernel integrates in place and leaves nothing else touched
        y = x0.copy()
        plant_kernels.integrate(y, float(u[0]), float(u[1]), T / n, n, plant.packed)
        np.testing.assert_array_equal(y, x)
    exact = solve_tick(plant, x0, u, 0.0, T)
    errors = [np.max(np.abs(plant.step(x0, u, T, substeps=n) - exact)) for n in (20, 40, 80)]
    for coarse, fine in itertools.pairwise(errors):
        assert 12.0 < coarse / fine < 20.0
    assert errors[-1] < 1e-8
    np.testing.assert_array_equal(x0, [5.0, 0.3, 5.0, -0.2, 0.2, 1.0])  # input untouched


def test_plant_refuses_bad_inputs() -> None:
    plant = PlanarQuadrotor()
    x, u = np.zeros(6), np.array([1.0, 0.0])
    for bad in (
        lambda: plant.step(x, u, 0.0),
        lambda: plant.step(x, u, -1e-3),
        lambda: plant.step(x, u, math.nan),
        lambda: plant.step(x, u, 1e-3, substeps=0),
        lambda: plant.step(np.full(6, math.nan), u, 1e-3),
        lambda: plant.step(np.zeros(5), u, 1e-3),
        lambda: plant.dynamics(x, np.array([math.inf, 0.0])),
        lambda: plant.saturate(np.zeros(3)),
    ):
        with pytest.raises(QuadcbfError):
            bad()


# ----------------------------------------------------------------------------------------
# rotor forces and saturation


@pytest.mark.parametrize("params", VEHICLES)
def test_rotor_force_conversion_round_trips(params: VehicleParams) -> None:
    rng = np.random.default_rng(3)
    plant = PlanarQuadrotor(params)
    mg, l = params.mass * params.gravity, params.arm_length
    for _ in range(500):
        u = np.array([rng.uniform(-1.0, 4.0) * mg, rng.normal(0.0, mg * l)])
        F = plant.rotor_forces(u)
        # independently: u1 = F_l + F_r and u2 = l (F_r - F_l)
        assert F[0] + F[1] == pytest.approx(u[0], rel=1e-13, abs=1e-13 * mg)
        assert l * (F[1] - F[0]) == pytest.approx(u[1], rel=1e-13, abs=1e-13 * mg * l)
        np.testing.assert_allclose(
            plant.inputs_from_rotor_forces(F), u, rtol=1e-13, atol=1e-13 * mg
        )
        G = rng.uniform(0.0, 2.0 * mg, 2)
        np.testing.assert_allclose(
            plant.rotor_forces(plant.inputs_from_rotor_forces(G)), G, rtol=1e-13, atol=1e-13 * mg
        )


@pytest.mark.parametrize("params", VEHICLES[:2])
def test_saturate_clips_each_rotor(params: VehicleParams) -> None:
    rng = np.random.default_rng(4)
    plant = PlanarQuadrotor(params)
    mg, l = params.mass * params.gravity, params.arm_length
    f_max = 0.5 * params.thrust_to_weight * mg
    assert plant.packed[PlantParam.ROTOR_FORCE_MAX] == pytest.approx(f_max, rel=1e-15)
    n_clipped = n_free = 0
    for _ in range(2000):
        Fl, Fr = rng.uniform(-0.5 * f_max, 1.5 * f_max, 2)
        u = np.array([Fl + Fr, l * (Fr - Fl)])
        applied, clipped = plant.saturate(u)
        want = np.clip([Fl, Fr], 0.0, f_max)
        outside = not (0.0 <= Fl <= f_max and 0.0 <= Fr <= f_max)
        assert clipped == outside
        np.testing.assert_allclose(plant.rotor_forces(applied), want, rtol=0, atol=1e-12 * mg)
        if clipped:
            n_clipped += 1
        else:
            n_free += 1
            np.testing.assert_array_equal(applied, u)  # untouched, not just close
    assert n_clipped > 100 and n_free > 100
    # the limits themselves are not clipping, nor is a round-off beyond them (1e-9 m g is
    # the documented tolerance); a real excess is
    for F in ([0.0, 0.0], [f_max, f_max], [0.0, f_max], [f_max, 0.0]):
        _, clipped = plant.saturate(plant.inputs_from_rotor_forces(np.array(F)))
        assert not clipped
    for F, excess in (([f_max, 0.5 * f_max], [1e-12, 0.0]), ([0.5 * f_max, 0.0], [0.0, -1e-12])):
        u = plant.inputs_from_rotor_forces(np.array(F) + np.array(excess) * mg)
        applied, clipped = plant.saturate(u)
        assert not clipped
        np.testing.assert_array_equal(applied, u)
        u = plant.inputs_from_rotor_forces(np.array(F) + 1e6 * np.array(excess) * mg)
        applied, clipped = plant.saturate(u)
        assert clipped
        np.testing.assert_allclose(plant.rotor_forces(applied), F, rtol=0, atol=1e-12 * mg)


def test_unlimited_actuator_clips_only_below_zero() -> None:
    params = VehicleParams(thrust_to_weight=None)
    plant = PlanarQuadrotor(params)
    assert math.isinf(plant.packed[PlantParam.ROTOR_FORCE_MAX])
    mg, l = params.mass * params.gravity, params.arm_length
    rng = np.random.default_rng(6)
    for _ in range(500):
        F = rng.uniform(0.0, 1e3 * mg, 2)
        u = plant.inputs_from_rotor_forces(F)
        applied, clipped = plant.saturate(u)
        assert not clipped
        np.testing.assert_array_equal(applied, u)
    applied, clipped = plant.saturate(np.array([0.5 * mg, 2.0 * mg * l]))  # F_l < 0
    assert clipped
    F = plant.rotor_forces(applied)
    assert F[0] == 0.0
    assert F[1] == pytest.approx(0.5 * (0.5 * mg + 2.0 * mg), rel=1e-13)


# ----------------------------------------------------------------------------------------
# closed-loop flights


def _flight_setup(params: VehicleParams):
    goal = np.array([6.0, 5.0])
    arena = Arena()
    obstacles = [Obstacle(0.3, Static(np.array([1.9, 1.85])), "rock")]
    controller = HierarchicalController(ControllerSettings(), params, SetPoint(goal), arena)
    x0 = np.array([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    return controller, ObstacleField(obstacles), x0


def test_rk4_agrees_with_dop853_in_closed_loop() -> None:
    params = VehicleParams()
    plant = PlanarQuadrotor(params)
    controller, field, x0 = _flight_setup(params)
    n = 2000  # 2 s at 1 kHz
    x = x0.copy()
    inputs = []
    worst_local = np.zeros(6)
    active: set[str] = set()
    for k in range(n):
        t = k * DT
        snap = field.at(t)
        cmd = controller.step(t, x, snap)
        u, _ = plant.saturate(cmd.u)
        inputs.append(u)
        active.update(cmd.position.active)
        x_rk4 = plant.step(x, u, DT)
        x_ref = solve_tick(plant, x, u, t, t + DT)
        worst_local = np.maximum(worst_local, np.abs(x_rk4 - x_ref))
        x = x_rk4
    # one tick of RK4 is exact to O(dt⁵): far below DOP853's own 1e-12 tolerance scale
    assert np.all(worst_local < 1e-10), worst_local
    # the flight did something: it moved and the obstacle's barrier was active
    assert np.hypot(x[0] - x0[0], x[2] - x0[2]) > 0.5
    assert "obstacle[0]" in active

    # open loop: replay the recorded piecewise-constant inputs into DOP853 from x0
    y = x0.copy()
    for k, u in enumerate(inputs):
        y = solve_tick(plant, y, u, k * DT, (k + 1) * DT)
    np.testing.assert_allclose(y, x, rtol=0, atol=1e-8)


class OwnPlant:
    """A plant written for this test only: eqs. 1-3, rotor clipping and classical RK4."""

    def __init__(self, p: VehicleParams) -> None:
        self.p = p
        t2w = p.thrust_to_weight
        self.f_max = math.inf if t2w is None else 0.5 * t2w * p.mass * p.gravity

    def f(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return reference_dynamics(x, u, self.p)

    def clip(self, u: np.ndarray) -> np.ndarray:
        l = self.p.arm_length
        Fl, Fr = 0.5 * (u[0] - u[1] / l), 0.5 * (u[0] + u[1] / l)
        cl, cr = min(max(Fl, 0.0), self.f_max), min(max(Fr, 0.0), self.f_max)
        if cl == Fl and cr == Fr:
            return np.asarray(u, dtype=float)
        return np.array([cl + cr, l * (cr - cl)])

    def advance(self, x: np.ndarray, u: np.ndarray, h: float) -> np.ndarray:
        k1 = self.f(x, u)
        k2 = self.f(x + (h / 2) * k1, u)
        k3 = self.f(x + (h / 2) * k2, u)
        k4 = self.f(x + h * k3, u)
        return x + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)


def test_controller_on_own_plant_flies_like_the_simulator() -> None:
    params = VehicleParams()
    goal = np.array([6.5, 6.0])
    arena = Arena()
    motions = [
        Static(np.array([1.9, 1.85])),
        ConstantVelocity(np.array([4.5, 1.0]), np.array([-0.8, 0.5])),
        Sinusoid(np.array([3.0, 3.0]), np.array([1.0, 0.5]), np.array([1.2, 0.7])),
    ]
    radii = [0.3, 0.3, 0.35]
    duration = 3.0
    rates = Rates()

    def make_controller() -> HierarchicalController:
        return HierarchicalController(ControllerSettings(), params, SetPoint(goal), arena, rates)

    x0 = np.array([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    field = ObstacleField([Obstacle(r, m) for r, m in zip(radii, motions, strict=True)])
    sim = Simulator(
        PlanarQuadrotor(params), arena, field, make_controller(), rates, duration,
        GoalTest(goal), stop_at_goal=False,
    )
    result = sim.run(x0)
    assert result.outcome == Outcome.TIME_LIMIT

    # the hand-written loop: obstacles sampled from their motions, controller.step, own
    # rotor clipping and own RK4 over each attitude tick
    controller = make_controller()
    plant = OwnPlant(params)
    n = round(duration * rates.attitude)
    dt = 1.0 / rates.attitude
    x = x0.copy()
    ys, zs, us = [x[0]], [x[2]], []
    active: set[str] = set()
    for k in range(n + 1):
        t = k * dt
        states = [m.state(t) for m in motions]
        snap = ObstacleSnapshot(
            np.array([s[0] for s in states]),
            np.array([s[1] for s in states]),
            np.array([s[2] for s in states]),
            np.array(radii),
        )
        cmd = controller.step(t, x, snap)
        active.update(cmd.position.active)
        u = plant.clip(cmd.u)
        us.append(u)
        if k == n:
            break
        x = plant.advance(x, u, dt)
        ys.append(x[0])
        zs.append(x[2])

    log = result.log
    assert len(log) == n + 1
    np.testing.assert_allclose(log["t"], np.arange(n + 1) * dt, rtol=0, atol=1e-12)
    np.testing.assert_allclose(log["y"], ys, rtol=0, atol=1e-12)
    np.testing.assert_allclose(log["z"], zs, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.column_stack([log["u1"], log["u2"]]), us, rtol=0, atol=1e-10)
    # and the flight went somewhere, past barriers of static and moving obstacles
    assert np.hypot(ys[-1] - x0[0], zs[-1] - x0[2]) > 1.0
    assert {"obstacle[0]", "obstacle[1]", "obstacle[2]"} <= active
