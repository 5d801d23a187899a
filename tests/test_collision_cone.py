"""The collision-cone barrier (``obstacle_barrier: collision_cone``, kernels/barriers.py):
its ``h`` against the cone's definition, its row against finite differences of ``h`` along
smooth trajectories past moving discs, its sign against a brute-force search of the straight
relative path, a flight through movers judged on the true geometry, and input validation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from kernel_buffers import attitude_qp
from quadcbf.errors import QuadcbfError
from quadcbf.kernels.barriers import cone_barrier
from quadcbf.kernels.layout import CONE_SPEED_EPS
from quadcbf.kernels.layout import BarrierMode
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Obstacle as Col
from quadcbf.kernels.layout import State
from quadcbf.runner import run
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve
from quadcbf.scenarios.builder import make_controller
from quadcbf.scenarios.builder import make_obstacles
from quadcbf.settings import PositionSettings
from test_barriers import MOVING
from test_barriers import Smooth
from test_barriers import barrier_flags
from test_barriers import barrier_params
from test_barriers import ddt
from test_barriers import kernel_rows
from test_barriers import motion_table
from test_barriers import random_motion
from test_barriers import sample_times


def cone_h(p_rel: np.ndarray, v_rel: np.ndarray, r: float) -> float:
    """The paper's definition: ``⟨p_rel, v_rel⟩ + |p_rel| |v_rel| cos φ`` with
    ``cos φ = sqrt(|p_rel|² - r²) / |p_rel|``."""
    dist = float(np.linalg.norm(p_rel))
    cos_phi = math.sqrt(dist * dist - r * r) / dist
    return float(p_rel @ v_rel) + dist * float(np.linalg.norm(v_rel)) * cos_phi


@pytest.mark.parametrize("kind", MOVING)
def test_cone_row_matches_its_definition_and_finite_differences(kind: str) -> None:
    """``h`` is the cone's (up to the regularisation's ``q ε``); ``G`` is ``∂h/∂v`` (the
    coefficient of ``a`` in ``ḣ``, by central differences in the state's velocity) and
    ``G a - c = ḣ + β h`` with ``ḣ`` by finite differences in time along the trajectory
    (so the obstacle's velocity and acceleration terms are checked too)."""
    rng = np.random.default_rng(300 + MOVING.index(kind))
    checked = 0
    for _ in range(8):
        n = int(rng.integers(1, 4))
        motions = [random_motion(kind, rng) for _ in range(n)]
        radii = rng.uniform(0.1, 0.8, n)
        inflation = float(rng.uniform(0.0, 0.3))
        beta = float(rng.uniform(1.0, 8.0))
        params = barrier_params(1.0, beta, inflation)
        flags = barrier_flags(BarrierMode.COLLISION_CONE)
        traj = Smooth(rng, 2, centre=5.0, spread=2.0)

        def h_of(s: float, motions=motions, radii=radii, traj=traj, params=params,
                 flags=flags) -> np.ndarray:
            return kernel_rows(traj.state(s), motion_table(motions, radii, s), params, flags)[2]

        for t in sample_times(motions, rng, 6):
            table = motion_table(motions, radii, t)
            x = traj.state(t)
            p, v, a = traj.x(t), traj.v(t), traj.a(t)
            centres = table[:, Col.CENTRE_Y : Col.CENTRE_Y + 2]
            velocities = table[:, Col.VELOCITY_Y : Col.VELOCITY_Y + 2]
            R = radii + inflation
            p_rel, v_rel = centres - p, velocities - v
            gap = np.linalg.norm(p_rel, axis=1) - R
            speed = np.linalg.norm(v_rel, axis=1)
            if np.any(gap < 0.2) or np.any(speed < 0.2):
                continue  # inside the disc, or where |w|_ε bends sharply: not this test
            G, c, h = kernel_rows(x, table, params, flags)
            for j in range(n):
                exact = cone_h(p_rel[j], v_rel[j], R[j])
                q = math.sqrt(float(p_rel[j] @ p_rel[j]) - R[j] ** 2)
                assert exact <= h[j] <= exact + q * CONE_SPEED_EPS * (1 + 1e-9)
            dv = 1e-6
            for axis, col in ((0, State.VY), (1, State.VZ)):
                up, down = x.copy(), x.copy()
                up[col] += dv
                down[col] -= dv
                dh = (kernel_rows(up, table, params, flags)[2]
                      - kernel_rows(down, table, params, flags)[2]) / (2 * dv)
                np.testing.assert_allclose(G[:, axis], dh, rtol=1e-6, atol=1e-6)
            hdot = ddt(h_of, t)
            scale = np.abs(hdot) + beta * np.abs(h)
            np.testing.assert_array_less(np.abs(G @ a - c - (hdot + beta * h)), 1e-6 * (1 + scale))
            checked += 1
    assert checked >= 5


def path_enters_disc(p_rel: np.ndarray, v_rel: np.ndarray, r: float) -> bool:
    """Brute force: whether the vehicle, moving straight at ``-v_rel`` relative to the disc
    at ``p_rel``, ever comes within ``r`` of its centre (dense samples of t >= 0)."""
    speed = float(np.linalg.norm(v_rel))
    horizon = 4.0 * float(np.linalg.norm(p_rel)) / speed  # well past the closest approach
    times = np.linspace(0.0, horizon, 40001)
    path = p_rel[None, :] + times[:, None] * v_rel[None, :]
    return bool(np.min(np.linalg.norm(path, axis=1)) < r)


def test_cone_sign_is_the_straight_path_test() -> None:
    """``h < 0`` exactly when the straight relative path enters the disc (ε = 0, and the
    kernel's ε agrees away from the cone's edge)."""
    rng = np.random.default_rng(17)
    entering = sampled = 0
    for _ in range(400):
        r = float(rng.uniform(0.2, 1.5))
        p_rel = rng.normal(0.0, 3.0, 2)
        v_rel = rng.normal(0.0, 1.5, 2)
        dist = float(np.linalg.norm(p_rel))
        if dist < r * 1.01 or np.linalg.norm(v_rel) < 0.05:
            continue
        # d = -p_rel, w = -v_rel
        h, _gy, _gz, _c = cone_barrier(-p_rel[0], -p_rel[1], -v_rel[0], -v_rel[1], 0.0, 0.0,
                                       r, 1.0, 0.0)
        unit = v_rel / np.linalg.norm(v_rel)
        miss = abs(p_rel[0] * unit[1] - p_rel[1] * unit[0]) - r  # line distance - r
        if abs(miss) < 1e-2 or abs(h) < 1e-9:
            continue  # grazing: the sampled path cannot decide
        enters = path_enters_disc(p_rel, v_rel, r)
        entering += enters
        sampled += 1
        assert (h < 0) == enters, (p_rel, v_rel, r, h)
        h_eps = cone_barrier(-p_rel[0], -p_rel[1], -v_rel[0], -v_rel[1], 0.0, 0.0, r, 1.0,
                             CONE_SPEED_EPS)[0]
        if abs(h) > math.sqrt(dist * dist - r * r) * CONE_SPEED_EPS:
            assert (h_eps < 0) == enters
    assert entering >= 20 and sampled - entering >= 20  # both signs were sampled


def test_cone_at_rest_and_inside_the_disc() -> None:
    """No relative motion: ``h = q ε > 0`` (safe) with a finite row; inside the disc the row
    is that of ``h = dᵀw`` (no ``1/q``)."""
    h, gy, gz, c = cone_barrier(2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 4.0, CONE_SPEED_EPS)
    assert h == pytest.approx(math.sqrt(3.0) * CONE_SPEED_EPS)
    assert (gy, gz) == (2.0, 0.0) and math.isfinite(c)
    h, gy, gz, c = cone_barrier(0.5, 0.0, -1.0, 0.3, 0.2, -0.1, 1.0, 4.0, CONE_SPEED_EPS)
    assert h == pytest.approx(-0.5)
    assert (gy, gz) == (0.5, 0.0)
    assert c == pytest.approx(0.5 * 0.2 - (1.0 + 0.09) - 4.0 * h)


def test_flight_through_movers_is_collision_free() -> None:
    """The built-in two-mover crossing under the collision cone: no contact on the true
    geometry, and the cone rows really were imposed (the flight differs from the default)."""
    cone = run(load_scenario("two_movers", ["controller.position.obstacle_barrier=collision_cone"]))
    default = run(load_scenario("two_movers"))
    m = cone.metrics
    assert not m["collision"] and m["min_clearance_all_m"] > 0.0
    assert m["min_clearance_m"] > 0.0
    assert not np.array_equal(cone.log["a_y"], default.log["a_y"])


def test_attitude_layer_reimposes_the_cone_rows() -> None:
    """The attitude QP's obstacle rows are the cone rows ``G a >= c`` with
    ``a = -g e_z + (u1/m) b(φ)``: ``(Gᵀb/m) u1 + δ_CBF >= c + g G_z``."""
    scenario = resolve(load_scenario("two_movers", [
        "controller.position.obstacle_barrier=collision_cone",
        "controller.position.selection=false",
    ]))
    ctrl = make_controller(scenario)
    snap = make_obstacles(scenario).at(5.0)
    x = np.array([3.5, 1.2, 4.6, -0.3, 0.1, 0.2])
    qp = attitude_qp(ctrl, 5.0, x, snap, u1d=3.0, phi_d=0.05)
    flags = ctrl.flags.copy()
    flags[Flag.SELECTION] = 0
    G, c, _h = kernel_rows(x, snap.table, ctrl.params, flags)
    mass, g = scenario.vehicle.mass, scenario.vehicle.gravity
    b = np.array([-math.sin(x[State.PHI]), math.cos(x[State.PHI])])
    n = len(c)  # the obstacle rows, then the walls, follow the CLF row
    np.testing.assert_allclose(qp.A[1 : 1 + n, 0], G @ b / mass, rtol=1e-12)
    np.testing.assert_array_equal(qp.A[1 : 1 + n, 3], np.ones(n))
    np.testing.assert_allclose(qp.lower[1 : 1 + n], c + g * G[:, 1], rtol=1e-12, atol=1e-12)


def test_barrier_mode_is_validated() -> None:
    assert PositionSettings(obstacle_barrier="collision_cone").obstacle_barrier == "collision_cone"
    with pytest.raises(ValueError, match="obstacle_barrier"):
        PositionSettings(obstacle_barrier="collision-cone")  # type: ignore[arg-type]
    with pytest.raises(QuadcbfError, match="obstacle_barrier"):
        load_scenario("two_movers", ["controller.position.obstacle_barrier=cone"])
