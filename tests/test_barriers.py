"""The barrier and Lyapunov rows of the kernels checked along random smooth trajectories
against finite differences in time, against their definitions, against a brute-force
ellipse distance and against the NumPy oracle of ``tests/oracle`` (DESIGN §1).

Every check goes through the compiled kernels: :func:`quadcbf.kernels.barriers.barrier_rows`
(obstacle and wall rows), :func:`quadcbf.kernels.ellipse.distance`,
:func:`quadcbf.kernels.barriers.shape_gap` / ``collision``, and the CLF and tilt rows that
:func:`quadcbf.kernels.position.assemble` and :func:`quadcbf.kernels.attitude.assemble`
write into the QP buffers.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.linalg import eigh
from scipy.optimize import minimize_scalar

from oracle.cbf import obstacle_barriers
from oracle.cbf import wall_barriers
from oracle.clf import RiccatiCLF
from quadcbf.certificates import care_double_integrator
from quadcbf.kernels import attitude
from quadcbf.kernels import position
from quadcbf.kernels.barriers import barrier_rows
from quadcbf.kernels.barriers import collision
from quadcbf.kernels.barriers import shape_gap
from quadcbf.kernels.ellipse import distance
from quadcbf.kernels.layout import FLAG_SIZE
from quadcbf.kernels.layout import MEMORY_SIZE
from quadcbf.kernels.layout import OBSTACLE_COLUMNS
from quadcbf.kernels.layout import PARAM_SIZE
from quadcbf.kernels.layout import BarrierMode
from quadcbf.kernels.layout import Flag
from quadcbf.kernels.layout import Hit
from quadcbf.kernels.layout import Memory
from quadcbf.kernels.layout import Obstacle as Col
from quadcbf.kernels.layout import Param
from quadcbf.kernels.layout import RowKind
from quadcbf.kernels.layout import Shape
from quadcbf.kernels.layout import SlackMode
from quadcbf.kernels.regions import Regions
from quadcbf.kernels.regions import scratch_sizes
from quadcbf.kernels.regions import views
from quadcbf.settings import CLFSettings
from quadcbf.world import Arena
from quadcbf.world import ConstantVelocity
from quadcbf.world import Motion
from quadcbf.world import Obstacle
from quadcbf.world import ObstacleField
from quadcbf.world import ObstacleSnapshot
from quadcbf.world import Sinusoid
from quadcbf.world import Static
from quadcbf.world import Waypoints
from quadcbf.world.geometry import gaps
from quadcbf.world.obstacles import Disc
from quadcbf.world.obstacles import Ellipse

Array = NDArray[np.float64]

EPS = 1e-3  # step of the five-point stencil: truncation O(ε⁴), rounding O(1e-16/ε)
EPS2 = 4e-3  # step of the second-derivative stencil: rounding O(1e-16/ε²)


def ddt(f: Callable[[float], Any], t: float, eps: float = EPS) -> Array:
    """Fourth-order central difference ``(-f(t+2ε) + 8f(t+ε) - 8f(t-ε) + f(t-2ε)) / 12ε``."""
    return (
        -np.asarray(f(t + 2 * eps))
        + 8 * np.asarray(f(t + eps))
        - 8 * np.asarray(f(t - eps))
        + np.asarray(f(t - 2 * eps))
    ) / (12 * eps)


def d2dt2(f: Callable[[float], Any], t: float, eps: float = EPS2) -> Array:
    """Fourth-order central second difference
    ``(-f(t+2ε) + 16f(t+ε) - 30f(t) + 16f(t-ε) - f(t-2ε)) / 12ε²``."""
    return (
        -np.asarray(f(t + 2 * eps))
        + 16 * np.asarray(f(t + eps))
        - 30 * np.asarray(f(t))
        + 16 * np.asarray(f(t - eps))
        - np.asarray(f(t - 2 * eps))
    ) / (12 * eps * eps)


def assert_derivative(fd: Array, analytic: Array, scale: float) -> None:
    """A finite difference matches an analytic derivative to ~1e-7 of the problem's scale."""
    np.testing.assert_allclose(fd, analytic, rtol=1e-7, atol=1e-7 * (1.0 + scale))


def assert_condition(lhs: Array, hddot: Array, hdot: Array, h: Array, alpha: float,
                     beta: float) -> None:
    """``G a - c == ḧ + βḣ + αh`` with ``ḣ``, ``ḧ`` by finite differences: to ~1e-6 of the
    size of the terms (a missing term of the condition is O(1) of them)."""
    rhs = hddot + beta * hdot + alpha * h
    scale = np.abs(hddot) + beta * np.abs(hdot) + alpha * np.abs(h)
    np.testing.assert_array_less(np.abs(lhs - rhs), 1e-6 * (1.0 + scale))


class Smooth:
    """A random smooth curve in R^k: cubic plus a sinusoid per axis, with exact ẋ and ẍ."""

    def __init__(self, rng: np.random.Generator, k: int, centre: float, spread: float) -> None:
        self.c = rng.normal(0.0, 1.0, (4, k)) * np.array([[spread], [1.0], [0.5], [0.2]])
        self.c[0] += centre
        self.A = rng.uniform(0.0, 1.0, k)
        self.w = rng.uniform(0.5, 3.0, k)
        self.psi = rng.uniform(0.0, 2 * math.pi, k)

    def x(self, t: float) -> Array:
        c = self.c
        return c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3 + self.A * np.sin(self.w * t + self.psi)

    def v(self, t: float) -> Array:
        c = self.c
        wave = self.A * self.w * np.cos(self.w * t + self.psi)
        return c[1] + 2 * c[2] * t + 3 * c[3] * t**2 + wave

    def a(self, t: float) -> Array:
        c = self.c
        return 2 * c[2] + 6 * c[3] * t - self.A * self.w**2 * np.sin(self.w * t + self.psi)

    def state(self, t: float) -> Array:
        """The vehicle state ``[y, ẏ, z, ż, 0, 0]`` on a 2-D curve."""
        p, v = self.x(t), self.v(t)
        return np.array([p[0], v[0], p[1], v[1], 0.0, 0.0])


# ----------------------------------------------------------------------------------------
# kernel plumbing


def barrier_params(alpha: float, beta: float, inflation: float,
                   arena: Arena | None = None) -> Array:
    """A controller parameter array holding what the barrier rows read."""
    params = np.zeros(PARAM_SIZE)
    params[Param.CBF_ALPHA] = alpha
    params[Param.CBF_BETA] = beta
    params[Param.INFLATION] = inflation
    box = arena if arena is not None else Arena()
    params[Param.Y_MIN], params[Param.Y_MAX] = box.y_min, box.y_max
    params[Param.Z_MIN], params[Param.Z_MAX] = box.z_min, box.z_max
    params[Param.SELECTION_HORIZON] = 1.0
    params[Param.ACCEL_BOUND] = 40.0
    return params


def barrier_flags(mode: BarrierMode = BarrierMode.TIME_VARYING, walls: bool = False) -> Array:
    flags = np.zeros(FLAG_SIZE, dtype=np.int64)
    flags[Flag.BARRIER_MODE] = mode
    flags[Flag.WALLS] = 1 if walls else 0
    flags[Flag.SELECTION] = 0
    return flags


def kernel_rows(x: Array, table: Array, params: Array, flags: Array) -> tuple[Array, Array, Array]:
    """``(G, c, h)`` of :func:`barrier_rows` at state ``x`` (every row kept)."""
    cap = table.shape[0] + 4
    G, c, h = np.full((cap, 2), np.nan), np.full(cap, np.nan), np.full(cap, np.nan)
    keep = np.zeros(cap, dtype=np.int64)
    k = barrier_rows(np.asarray(x, dtype=float), np.ascontiguousarray(table), params, flags,
                     0.0, G, c, h, keep)
    assert np.all(keep[:k] == 1)
    return G[:k], c[:k], h[:k]


def ellipse_table(n: int, rng: np.random.Generator) -> Array:
    """Shape columns of ``n`` random rotated ellipses (centres filled in later)."""
    table = np.zeros((n, OBSTACLE_COLUMNS))
    ab = rng.uniform(0.2, 1.5, (n, 2))
    table[:, Col.SHAPE] = Shape.ELLIPSE
    table[:, Col.SIZE_A] = ab[:, 0]
    table[:, Col.SIZE_B] = ab[:, 1]
    table[:, Col.ANGLE] = rng.uniform(-math.pi, math.pi, n)
    table[:, Col.BOUND] = ab.max(axis=1)
    return table


# ----------------------------------------------------------------------------------------
# brute-force ellipse geometry

BOUNDARY_SAMPLES = 200_000
_THETA = np.linspace(0.0, 2 * math.pi, BOUNDARY_SAMPLES, endpoint=False)
_COS, _SIN = np.cos(_THETA), np.sin(_THETA)


def brute_ellipse(p: Array, centre: Array, a: float, b: float,
                  angle: float) -> tuple[float, Array, float, Array]:
    """``(signed distance, foot point, curvature, outward normal)`` of ``p`` and the
    ellipse, by dense sampling of the parametrised boundary ``c + R(θ₀)(a cos θ, b sin θ)``
    and a bounded scalar refinement of ``θ`` around the best sample; the curvature is the
    parametric ``ab / (a² sin²θ + b² cos²θ)^{3/2}`` and the normal ``∝ R(θ₀)(b cos θ,
    a sin θ)`` at the foot point."""
    ca, sa = math.cos(angle), math.sin(angle)
    du, dv = p[0] - centre[0], p[1] - centre[1]
    pu, pv = ca * du + sa * dv, -sa * du + ca * dv
    d2 = (a * _COS - pu) ** 2 + (b * _SIN - pv) ** 2
    k = int(np.argmin(d2))
    step = 2 * math.pi / BOUNDARY_SAMPLES

    def sq(theta: float) -> float:
        return (a * math.cos(theta) - pu) ** 2 + (b * math.sin(theta) - pv) ** 2

    res = minimize_scalar(sq, bounds=(_THETA[k] - 2 * step, _THETA[k] + 2 * step),
                          method="bounded", options={"xatol": 1e-14})
    theta = float(res.x) if res.fun < d2[k] else float(_THETA[k])
    dist = math.sqrt(min(float(res.fun), float(d2[k])))
    inside = (pu / a) ** 2 + (pv / b) ** 2 < 1.0
    qu, qv = a * math.cos(theta), b * math.sin(theta)
    foot = np.array([centre[0] + ca * qu - sa * qv, centre[1] + sa * qu + ca * qv])
    kappa = a * b / (a**2 * math.sin(theta) ** 2 + b**2 * math.cos(theta) ** 2) ** 1.5
    nu, nv = b * math.cos(theta), a * math.sin(theta)
    normal = np.array([ca * nu - sa * nv, sa * nu + ca * nv]) / math.hypot(nu, nv)
    return (-dist if inside else dist), foot, kappa, normal


def random_ellipse(rng: np.random.Generator) -> tuple[Array, float, float, float]:
    centre = rng.uniform(-3, 3, 2)
    a, b = rng.uniform(0.2, 2.0, 2)
    return centre, float(a), float(b), float(rng.uniform(-math.pi, math.pi))


def point_at(rng: np.random.Generator, centre: Array, a: float, b: float, angle: float,
             level: float) -> Array:
    """A point on the scaled boundary ``(u/a)² + (v/b)² = level²``: outside when
    ``level > 1``, near the surface when ``level ≈ 1``."""
    th = rng.uniform(0, 2 * math.pi)
    u, v = level * a * math.cos(th), level * b * math.sin(th)
    ca, sa = math.cos(angle), math.sin(angle)
    return centre + np.array([ca * u - sa * v, sa * u + ca * v])


# ----------------------------------------------------------------------------------------
# motion models


def random_motion(kind: str, rng: np.random.Generator) -> Motion:
    if kind == "static":
        return Static(rng.uniform(0, 10, 2))
    if kind == "constant_velocity":
        return ConstantVelocity(rng.uniform(0, 10, 2), rng.normal(0, 1.5, 2), t0=rng.uniform(-1, 1))
    if kind == "sinusoid":
        return Sinusoid(
            rng.uniform(3, 7, 2), rng.uniform(0.2, 2.0, 2), rng.uniform(0.3, 3.0, 2),
            rng.uniform(0, 2 * math.pi, 2),
        )
    if kind == "waypoints":
        return Waypoints(rng.uniform(0, 10, (4, 2)), speed=rng.uniform(0.3, 2.0), loop=True)
    if kind == "waypoints_once":
        # flown once, slowly enough to be still on its way at t = 3 s
        return Waypoints(
            np.array([[1.0, 1.0], [9.0, 2.0], *rng.uniform(0, 10, (2, 2))]),
            speed=rng.uniform(0.3, 2.0), loop=False,
        )
    raise AssertionError(kind)


MOVING = ["constant_velocity", "sinusoid", "waypoints", "waypoints_once"]
KINDS = ["static", *MOVING]


def inside_segment(m: Motion, t: float, margin: float) -> bool:
    """Whether ``t ± margin`` stays within one straight segment of a waypoint path (and, for
    a path flown once, before its end); always true for the smooth motions."""
    if not isinstance(m, Waypoints):
        return True
    s0, s1 = m.speed * (t - margin), m.speed * (t + margin)
    if m.loop:
        period = m.total
        s0, s1 = s0 - period * math.floor(s0 / period), s1 - period * math.floor(s0 / period)
    elif s1 >= m.total or s0 < 0:
        return False
    corners = m.cumulative
    return not np.any((corners > s0) & (corners < s1))


def sample_times(motions: list[Motion], rng: np.random.Generator, n: int) -> list[float]:
    """``n`` random times in [0, 3] s at which every motion is smooth over both stencils."""
    times: list[float] = []
    for _ in range(100 * n):
        t = float(rng.uniform(0.0, 3.0))
        if all(inside_segment(m, t, 3 * EPS2) for m in motions):
            times.append(t)
            if len(times) == n:
                return times
    raise AssertionError("no smooth sample times")


@pytest.mark.parametrize("kind", KINDS)
def test_motion_derivatives_match_finite_differences(kind: str) -> None:
    rng = np.random.default_rng(KINDS.index(kind))
    for _ in range(10):
        m = random_motion(kind, rng)
        for t in sample_times([m], rng, 10):
            o, od, odd = m.state(t)
            assert o.shape == od.shape == odd.shape == (2,)
            scale = float(np.max(np.abs(o)))
            assert_derivative(ddt(lambda s, m=m: m.state(s)[0], t), od, scale)
            assert_derivative(ddt(lambda s, m=m: m.state(s)[1], t), odd, scale)


def test_motion_models_follow_their_definitions() -> None:
    rng = np.random.default_rng(8)
    o0, v = rng.normal(size=2), rng.normal(size=2)
    cv = ConstantVelocity(o0, v, t0=0.7)
    np.testing.assert_allclose(cv.state(2.7)[0], o0 + 2.0 * v, rtol=1e-14)
    amp, omega, psi = rng.uniform(0.2, 2, 2), rng.uniform(0.3, 3, 2), rng.uniform(0, 6, 2)
    sine = Sinusoid(o0, amp, omega, psi)
    np.testing.assert_allclose(sine.state(1.3)[0], o0 + amp * np.sin(omega * 1.3 + psi),
                               rtol=1e-14, atol=1e-14)
    pts = np.array([[1.0, 1.0], [4.0, 1.0], [4.0, 5.0]])  # legs of 3 m and 4 m
    wp = Waypoints(pts, speed=2.0, loop=True)  # closing leg 5 m: period 12 m / 2 m/s = 6 s
    np.testing.assert_allclose(wp.state(0.0)[0], pts[0], atol=1e-14)
    np.testing.assert_allclose(wp.state(1.5)[0], pts[1], atol=1e-12)
    np.testing.assert_allclose(wp.state(3.5)[0], pts[2], atol=1e-12)
    np.testing.assert_allclose(wp.state(6.0 + 0.5)[0], [2.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(wp.state(2.5)[1], [0.0, 2.0], atol=1e-14)
    np.testing.assert_allclose(wp.state(5.0)[1], [-1.2, -1.6], atol=1e-14)
    once = Waypoints(pts, speed=2.0, loop=False)
    end = once.state(100.0)
    np.testing.assert_allclose(end[0], pts[-1])
    assert not np.any(end[1]) and not np.any(end[2])
    for m in (Static(o0), cv, wp, sine):
        o, od, odd = m.state(1.0)
        o[:] = od[:] = odd[:] = 99.0  # a caller scribbling on the answer
        assert not np.any(m.state(1.0)[0] == 99.0)


class Spiral:
    """A motion model that is not a built-in one (asked by the field one by one)."""

    def state(self, t: float) -> tuple[Array, Array, Array]:
        return (np.array([5 + math.cos(t), 5 + math.sin(t)]),
                np.array([-math.sin(t), math.cos(t)]),
                np.array([-math.cos(t), -math.sin(t)]))


def test_obstacle_field_samples_every_motion_into_the_table() -> None:
    rng = np.random.default_rng(9)
    motions: list[Motion] = [random_motion(k, rng) for k in KINDS]
    motions.insert(2, Spiral())
    shapes: list[Disc | Ellipse | float] = [
        0.3, Disc(0.4), Ellipse((0.8, 0.3), 0.5), 0.5, Ellipse((0.2, 0.6), -1.0), Disc(0.7)
    ]
    field = ObstacleField([Obstacle(s, m, f"o{j}") for j, (s, m) in
                           enumerate(zip(shapes, motions, strict=True))])
    np.testing.assert_array_equal(field.radius, [0.3, 0.4, 0.8, 0.5, 0.6, 0.7])
    for t in rng.uniform(0, 5, 6):
        snap = field.at(float(t))
        assert snap.table.shape == (6, OBSTACLE_COLUMNS)
        for j, m in enumerate(motions):
            o, od, odd = m.state(float(t))
            np.testing.assert_allclose(snap.position[j], o, rtol=1e-14, atol=1e-14)
            np.testing.assert_allclose(snap.velocity[j], od, rtol=1e-14, atol=1e-14)
            np.testing.assert_allclose(snap.acceleration[j], odd, rtol=1e-14, atol=1e-14)
        np.testing.assert_array_equal(snap.table[:, Col.SHAPE], [0, 0, 1, 0, 1, 0])
        np.testing.assert_array_equal(snap.table[[2, 4], Col.SIZE_A], [0.8, 0.2])
        np.testing.assert_array_equal(snap.table[[2, 4], Col.SIZE_B], [0.3, 0.6])
        np.testing.assert_array_equal(snap.table[[2, 4], Col.ANGLE], [0.5, -1.0])
        np.testing.assert_array_equal(snap.radius, field.radius)
        # the named columns are views of the table
        for view in (snap.position, snap.velocity, snap.acceleration, snap.radius):
            assert np.shares_memory(view, snap.table)


# ----------------------------------------------------------------------------------------
# disc barriers


def motion_table(motions: list[Motion], radii: Array, t: float) -> Array:
    """The obstacle table of discs following ``motions``, built from their states."""
    states = [m.state(t) for m in motions]
    return ObstacleSnapshot(
        np.array([s[0] for s in states]), np.array([s[1] for s in states]),
        np.array([s[2] for s in states]), radii,
    ).table


@pytest.mark.parametrize("kind", KINDS)
def test_disc_barrier_row_matches_finite_differences(kind: str) -> None:
    rng = np.random.default_rng(100 + KINDS.index(kind))
    for _ in range(6):
        n = int(rng.integers(1, 6))
        motions = [random_motion(kind, rng) for _ in range(n)]
        radii = rng.uniform(0.1, 1.0, n)
        inflation = float(rng.uniform(0.0, 0.3))
        beta = float(rng.uniform(1.0, 8.0))
        alpha = float(rng.uniform(0.1, beta**2 / 4))
        params, flags = barrier_params(alpha, beta, inflation), barrier_flags()
        traj = Smooth(rng, 2, centre=5.0, spread=2.0)

        def h_of(s: float, motions=motions, radii=radii, traj=traj, params=params,
                 flags=flags) -> Array:
            return kernel_rows(traj.state(s), motion_table(motions, radii, s), params, flags)[2]

        for t in sample_times(motions, rng, 6):
            table = motion_table(motions, radii, t)
            G, c, h = kernel_rows(traj.state(t), table, params, flags)
            assert G.shape == (n, 2)
            p, a = traj.x(t), traj.a(t)
            d = p - table[:, Col.CENTRE_Y : Col.CENTRE_Y + 2]
            R = radii + inflation
            h_def = np.sum(d * d, axis=1) - R**2
            scale = float(np.max(np.abs(h_def)))
            np.testing.assert_allclose(h, h_def, rtol=1e-13, atol=1e-13 * scale)
            # G is the gradient of h in p (the coefficient of a in ḧ)
            np.testing.assert_allclose(G, 2 * d, rtol=1e-13, atol=1e-13 * (1 + scale))
            hdot, hddot = ddt(h_of, t), d2dt2(h_of, t)
            assert_condition(G @ a - c, hddot, hdot, h, alpha, beta)


@pytest.mark.parametrize("kind", KINDS)
def test_time_invariant_rows_are_those_of_the_frozen_obstacle(kind: str) -> None:
    rng = np.random.default_rng(200 + KINDS.index(kind))
    alpha, beta = 3.0, 4.0
    params = barrier_params(alpha, beta, 0.15)
    tv_flags, ti_flags = barrier_flags(), barrier_flags(BarrierMode.TIME_INVARIANT)
    for _ in range(6):
        n = int(rng.integers(1, 6))
        motions = [random_motion(kind, rng) for _ in range(n)]
        radii = rng.uniform(0.1, 1.0, n)
        traj = Smooth(rng, 2, centre=5.0, spread=2.0)
        t = sample_times(motions, rng, 1)[0]
        table = motion_table(motions, radii, t)
        x = traj.state(t)
        tv = kernel_rows(x, table, params, tv_flags)
        ti = kernel_rows(x, table, params, ti_flags)
        frozen = table.copy()
        frozen[:, Col.VELOCITY_Y : Col.ACCEL_Z + 1] = 0.0
        for got, want in zip(ti, kernel_rows(x, frozen, params, tv_flags), strict=True):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(ti[2], tv[2])
        np.testing.assert_array_equal(ti[0], tv[0])

        # and it satisfies the condition along the trajectory with the obstacle held still
        def h_frozen(s: float, frozen=frozen, traj=traj) -> Array:
            return kernel_rows(traj.state(s), frozen, params, tv_flags)[2]

        G, c, h = ti
        assert_condition(G @ traj.a(t) - c, d2dt2(h_frozen, t), ddt(h_frozen, t), h, alpha,
                         beta)
        if kind == "static":
            np.testing.assert_array_equal(ti[1], tv[1])
        else:
            assert np.all(np.abs(ti[1] - tv[1]) > 1e-9)


def test_no_obstacle_rows_in_mode_none() -> None:
    rng = np.random.default_rng(250)
    table = motion_table([random_motion("sinusoid", rng) for _ in range(3)],
                         rng.uniform(0.2, 1, 3), 0.5)
    x = Smooth(rng, 2, 5.0, 1.0).state(0.5)
    params = barrier_params(3.0, 4.0, 0.1)
    assert kernel_rows(x, table, params, barrier_flags(BarrierMode.NONE))[0].shape == (0, 2)
    G, _, _ = kernel_rows(x, table, params, barrier_flags(BarrierMode.NONE, walls=True))
    np.testing.assert_array_equal(G, [[1, 0], [-1, 0], [0, 1], [0, -1]])


# ----------------------------------------------------------------------------------------
# walls


def test_wall_rows_match_finite_differences() -> None:
    rng = np.random.default_rng(300)
    for _ in range(15):
        y0, z0 = rng.uniform(-2, 1, 2)
        arena = Arena(y0, y0 + rng.uniform(5, 15), z0, z0 + rng.uniform(5, 15))
        inflation = float(rng.uniform(0, 0.3))
        beta = float(rng.uniform(1, 8))
        alpha = float(rng.uniform(0.1, beta**2 / 4))
        params = barrier_params(alpha, beta, inflation, arena)
        flags = barrier_flags(walls=True)
        traj = Smooth(rng, 2, centre=4.0, spread=1.0)
        table = motion_table([Static(np.array([50.0, 50.0]))], np.array([0.5]), 0.0)

        def h_of(s: float, traj=traj, params=params, flags=flags, table=table) -> Array:
            return kernel_rows(traj.state(s), table, params, flags)[2][1:]

        for t in rng.uniform(0, 5, 4):
            G, c, h = (r[1:] for r in kernel_rows(traj.state(t), table, params, flags))
            p, a = traj.x(t), traj.a(t)
            h_def = np.array(
                [p[0] - arena.y_min, arena.y_max - p[0], p[1] - arena.z_min, arena.z_max - p[1]]
            ) - inflation
            np.testing.assert_allclose(h, h_def, rtol=1e-13, atol=1e-13 * (1 + np.abs(p).max()))
            np.testing.assert_array_equal(G, [[1, 0], [-1, 0], [0, 1], [0, -1]])
            assert_condition(G @ a - c, d2dt2(h_of, t), ddt(h_of, t), h, alpha, beta)
            # walls do not move: the time-invariant and no-obstacle modes give the same rows
            for mode in (BarrierMode.TIME_INVARIANT, BarrierMode.NONE):
                other = kernel_rows(traj.state(t), table, params, barrier_flags(mode, walls=True))
                for got, want in zip((r[-4:] for r in other), (G, c, h), strict=True):
                    np.testing.assert_array_equal(got, want)


# ----------------------------------------------------------------------------------------
# the oracle


def test_kernel_rows_equal_the_numpy_oracle() -> None:
    rng = np.random.default_rng(350)
    for trial in range(40):
        n = int(rng.integers(0, 8))
        snap = ObstacleSnapshot(rng.uniform(0, 10, (n, 2)), rng.normal(0, 2, (n, 2)),
                                rng.normal(0, 2, (n, 2)), rng.uniform(0.1, 1.5, n))
        arena = Arena(*rng.uniform(-1, 0, 1), *rng.uniform(10, 11, 1),
                      *rng.uniform(-1, 0, 1), *rng.uniform(10, 11, 1))
        inflation, beta = float(rng.uniform(0, 0.3)), float(rng.uniform(1, 8))
        alpha = float(rng.uniform(0.1, beta**2 / 4))
        p, v = rng.uniform(0, 10, 2), rng.normal(0, 3, 2)
        x = np.array([p[0], v[0], p[1], v[1], rng.normal(), rng.normal()])
        params = barrier_params(alpha, beta, inflation, arena)
        tv = trial % 2 == 0
        mode = BarrierMode.TIME_VARYING if tv else BarrierMode.TIME_INVARIANT
        G, c, h = kernel_rows(x, snap.table, params, barrier_flags(mode, walls=True))
        obs = obstacle_barriers(p, v, snap, inflation, alpha, beta, time_varying=tv)
        walls = wall_barriers(p, v, arena, inflation, alpha, beta)
        for got, want in ((G, np.vstack([obs.G, walls.G])), (c, np.concatenate([obs.c, walls.c])),
                          (h, np.concatenate([obs.h, walls.h]))):
            np.testing.assert_allclose(got, want, rtol=1e-12,
                                       atol=1e-12 * (1 + np.abs(want).max()))


# ----------------------------------------------------------------------------------------
# ellipses


def test_ellipse_distance_matches_brute_force() -> None:
    rng = np.random.default_rng(400)
    levels = [1.0 + 1e-6, 1.001, 1.05, 1.5, 3.0, 0.999, 0.7, 0.2]  # outside, near, inside
    for _ in range(8):
        centre, a, b, angle = random_ellipse(rng)
        for level in levels:
            p = point_at(rng, centre, a, b, angle, level)
            dist, ny, nz, kappa = distance(p[0], p[1], centre[0], centre[1], a, b, angle)
            want, foot, kappa_want, n_want = brute_ellipse(p, centre, a, b, angle)
            assert dist == pytest.approx(want, abs=1e-9 * max(a, b))
            assert (dist > 0) == (level > 1)
            # the outward normal and the curvature of the boundary at the foot point
            np.testing.assert_allclose([ny, nz], n_want, atol=1e-6)
            assert kappa == pytest.approx(kappa_want, rel=1e-6)
            if abs(want) > 1e-3:  # p - q is along the normal: outward outside, inward inside
                np.testing.assert_allclose((p - foot) / want, n_want, atol=1e-6)
            assert math.hypot(ny, nz) == pytest.approx(1.0, abs=1e-14)


def test_ellipse_distance_of_a_circle_and_on_the_axes() -> None:
    # special cases with closed forms: a circle, and points on the ellipse's own axes
    rng = np.random.default_rng(401)
    for _ in range(20):
        c, r = rng.uniform(-3, 3, 2), float(rng.uniform(0.2, 2))
        p = rng.uniform(-6, 6, 2)
        dist, ny, nz, kappa = distance(p[0], p[1], c[0], c[1], r, r, float(rng.uniform(-3, 3)))
        assert dist == pytest.approx(np.linalg.norm(p - c) - r, abs=1e-12)
        np.testing.assert_allclose([ny, nz], (p - c) / np.linalg.norm(p - c), atol=1e-12)
        assert kappa == pytest.approx(1 / r, rel=1e-12)
    a, b = 2.0, 0.5
    assert distance(3.0, 0.0, 0.0, 0.0, a, b, 0.0)[0] == pytest.approx(1.0, abs=1e-14)
    assert distance(0.0, 1.5, 0.0, 0.0, a, b, 0.0)[0] == pytest.approx(1.0, abs=1e-14)
    # turned by 90°: the long axis along z
    assert distance(0.0, 3.0, 0.0, 0.0, a, b, math.pi / 2)[0] == pytest.approx(1.0, abs=1e-12)
    assert distance(1.5, 0.0, 0.0, 0.0, a, b, math.pi / 2)[0] == pytest.approx(1.0, abs=1e-12)


def test_ellipse_distance_inside_on_the_long_axis() -> None:
    a, b = 2.0, 1.0
    for angle, centre in ((0.0, (0.0, 0.0)), (0.6, (3.0, -1.0))):
        for pu in (0.0, 0.5, 1.0, 1.4, -0.8):
            p = np.array(centre) + pu * np.array([math.cos(angle), math.sin(angle)])
            dist, ny, nz, kappa = distance(p[0], p[1], centre[0], centre[1], a, b, angle)
            want, _, kappa_want, _ = brute_ellipse(p, np.array(centre), a, b, angle)
            # closed form inside the evolute: two foot points off the axis
            assert want == pytest.approx(-b * math.sqrt(1 - pu**2 / (a**2 - b**2)), abs=1e-9)
            assert dist == pytest.approx(want, abs=1e-9)
            assert math.isfinite(ny) and math.isfinite(nz) and math.isfinite(kappa)
            assert kappa == pytest.approx(kappa_want, rel=1e-6)


ELLIPSE_MOTIONS = ["static", "constant_velocity", "sinusoid"]


def ellipse_motion(kind: str, rng: np.random.Generator) -> Motion:
    if kind == "static":
        return Static(rng.uniform(3, 7, 2))
    if kind == "constant_velocity":
        return ConstantVelocity(rng.uniform(3, 7, 2), rng.normal(0, 1.5, 2), t0=rng.uniform(-1, 1))
    return Sinusoid(rng.uniform(4, 6, 2), rng.uniform(0.2, 1.5, 2), rng.uniform(0.3, 3.0, 2),
                    rng.uniform(0, 2 * math.pi, 2))


@pytest.mark.parametrize("kind", ELLIPSE_MOTIONS)
@pytest.mark.parametrize("mode", [BarrierMode.TIME_VARYING, BarrierMode.TIME_INVARIANT])
def test_ellipse_barrier_row_matches_finite_differences(kind: str, mode: BarrierMode) -> None:
    rng = np.random.default_rng(500 + 10 * ELLIPSE_MOTIONS.index(kind) + int(mode))
    checked = 0
    for _ in range(12):
        n = int(rng.integers(1, 4))
        shapes = ellipse_table(n, rng)
        motions = [ellipse_motion(kind, rng) for _ in range(n)]
        inflation = float(rng.uniform(0.0, 0.3))
        beta = float(rng.uniform(1.0, 8.0))
        alpha = float(rng.uniform(0.1, beta**2 / 4))
        params, flags = barrier_params(alpha, beta, inflation), barrier_flags(mode)
        traj = Smooth(rng, 2, centre=5.0, spread=2.5)
        t0 = float(rng.uniform(0, 3))
        frozen = mode == BarrierMode.TIME_INVARIANT

        def table_at(s: float, shapes=shapes, motions=motions, t0=t0, frozen=frozen) -> Array:
            table = shapes.copy()
            for j, m in enumerate(motions):
                o, od, odd = m.state(t0 if frozen else s)
                table[j, Col.CENTRE_Y : Col.CENTRE_Y + 2] = o
                if not frozen:
                    table[j, Col.VELOCITY_Y : Col.VELOCITY_Y + 2] = od
                    table[j, Col.ACCEL_Y : Col.ACCEL_Y + 2] = odd
            return table

        def h_of(s: float, table_at=table_at, traj=traj, params=params) -> Array:
            return kernel_rows(traj.state(s), table_at(s), params, barrier_flags())[2]

        for t in rng.uniform(0, 3, 6) if not frozen else [t0]:
            table = table_at(t)
            if frozen:  # the time-invariant row of the moving obstacle
                moving = table.copy()
                for j, m in enumerate(motions):
                    _, od, odd = m.state(t)
                    moving[j, Col.VELOCITY_Y : Col.VELOCITY_Y + 2] = od
                    moving[j, Col.ACCEL_Y : Col.ACCEL_Y + 2] = odd
                table = moving
            G, c, h = kernel_rows(traj.state(t), table, params, flags)
            p = traj.x(t)
            brute = [brute_ellipse(p, table[j, :2], *table[j, Col.SIZE_A : Col.ANGLE + 1])
                     for j in range(n)]
            dist = np.array([b[0] for b in brute])
            if np.any(dist < 0.05):  # the barrier is smooth outside the ellipse only
                continue
            np.testing.assert_allclose(h, dist - inflation, rtol=0, atol=1e-9)
            # G = n = ∇dist, the outward unit normal at the foot point
            np.testing.assert_allclose(G, np.array([b[3] for b in brute]), atol=1e-6)
            assert_condition(G @ traj.a(t) - c, d2dt2(h_of, t), ddt(h_of, t), h, alpha, beta)
            checked += 1
    assert checked >= 10


def test_ellipse_rows_of_a_moving_ellipse_differ_from_its_frozen_rows() -> None:
    rng = np.random.default_rng(550)
    params = barrier_params(3.0, 4.0, 0.1)
    shapes = ellipse_table(3, rng)
    for _ in range(10):
        table = shapes.copy()
        table[:, Col.CENTRE_Y : Col.CENTRE_Y + 2] = rng.uniform(3, 7, (3, 2))
        table[:, Col.VELOCITY_Y : Col.ACCEL_Z + 1] = rng.normal(0, 1, (3, 4))
        x = Smooth(rng, 2, 5.0, 3.0).state(0.0)
        tv = kernel_rows(x, table, params, barrier_flags())
        ti = kernel_rows(x, table, params, barrier_flags(BarrierMode.TIME_INVARIANT))
        frozen = table.copy()
        frozen[:, Col.VELOCITY_Y : Col.ACCEL_Z + 1] = 0.0
        for got, want in zip(ti, kernel_rows(x, frozen, params, barrier_flags()), strict=True):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(ti[2], tv[2])
        assert np.all(np.abs(ti[1] - tv[1]) > 1e-9)


def mixed_table(rng: np.random.Generator, n: int) -> Array:
    """Random discs and ellipses with random centres."""
    table = ellipse_table(n, rng)
    discs = rng.random(n) < 0.4
    table[discs, Col.SHAPE] = Shape.DISC
    table[discs, Col.SIZE_B] = table[discs, Col.SIZE_A]
    table[discs, Col.ANGLE] = 0.0
    table[discs, Col.BOUND] = table[discs, Col.SIZE_A]
    table[:, Col.CENTRE_Y : Col.CENTRE_Y + 2] = rng.uniform(1, 9, (n, 2))
    return table


def brute_gap(p: Array, row: Array, radius: float) -> float:
    """Gap between a disc of ``radius`` at ``p`` and the obstacle's shape, by brute force
    for an ellipse and by ``|p - o| - r`` for a disc."""
    if row[Col.SHAPE] == Shape.DISC:
        return float(np.linalg.norm(p - row[:2]) - row[Col.SIZE_A] - radius)
    return brute_ellipse(p, row[:2], row[Col.SIZE_A], row[Col.SIZE_B], row[Col.ANGLE])[0] - radius


def test_shape_gap_and_collision_match_brute_force() -> None:
    rng = np.random.default_rng(600)
    arena = np.array([0.0, 10.0, 0.0, 10.0])
    outcomes = {Hit.NONE: 0, Hit.OBSTACLE: 0, Hit.WALL: 0}
    for _ in range(60):
        table = mixed_table(rng, int(rng.integers(1, 5)))
        radius = float(rng.uniform(0.05, 0.4))
        p = rng.uniform(-0.3, 10.3, 2)
        if rng.random() < 0.4:  # near an obstacle
            p = table[0, :2] + rng.uniform(-1.5, 1.5, 2)
        x = np.array([p[0], 0.1, p[1], -0.2, 0.0, 0.0])
        want = np.array([brute_gap(p, row, radius) for row in table])
        got = np.array([shape_gap(p[0], p[1], table, j, radius) for j in range(len(table))])
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
        sides = np.array([p[0] - arena[0], arena[1] - p[0], p[1] - arena[2], arena[3] - p[1]])
        sides = sides - radius
        if min(np.abs(want).min(), np.abs(sides).min()) < 1e-6:
            continue  # too close to a touch to call
        hit, index = collision(x, table, radius, arena)
        if want.min() < 0:
            assert (hit, index) == (Hit.OBSTACLE, int(np.argmin(want)))
        elif sides.min() < 0:
            assert (hit, index) == (Hit.WALL, int(np.argmin(sides)))
        else:
            assert (hit, index) == (Hit.NONE, -1)
        outcomes[Hit(hit)] += 1
    assert min(outcomes.values()) >= 5, outcomes


def test_collision_sees_the_true_ellipse_not_its_bounding_disc() -> None:
    # inside the bounding disc of a flat ellipse, well off its surface: no collision
    table = np.zeros((1, OBSTACLE_COLUMNS))
    table[0, [Col.CENTRE_Y, Col.CENTRE_Z]] = 5.0, 5.0
    table[0, Col.SHAPE] = Shape.ELLIPSE
    table[0, [Col.SIZE_A, Col.SIZE_B, Col.ANGLE, Col.BOUND]] = 2.0, 0.3, math.pi / 4, 2.0
    arena = np.array([0.0, 10.0, 0.0, 10.0])
    off_axis = np.array([5.0 - 1.0, 0.0, 5.0 + 1.0, 0.0, 0.0, 0.0])  # 1.414 m from the centre
    assert collision(off_axis, table, 0.2, arena) == (Hit.NONE, -1)
    on_axis = np.array([5.0 + 1.0, 0.0, 5.0 + 1.0, 0.0, 0.0, 0.0])  # on the long axis
    assert collision(on_axis, table, 0.2, arena) == (Hit.OBSTACLE, 0)


def test_geometry_gaps_match_brute_force() -> None:
    rng = np.random.default_rng(650)
    shapes: list[Disc | Ellipse] = [Disc(0.4), Ellipse((1.2, 0.3), 0.7),
                                    Ellipse((0.25, 0.9), -2.0), Disc(1.0)]
    T, N = 12, len(shapes)
    cy, cz = rng.uniform(2, 8, (T, N)), rng.uniform(2, 8, (T, N))
    y, z = rng.uniform(0, 10, T), rng.uniform(0, 10, T)
    radius = 0.15
    got = gaps(shapes, cy, cz, y, z, radius)
    assert got.shape == (T, N)
    for k in range(T):
        for j, s in enumerate(shapes):
            row = np.zeros(OBSTACLE_COLUMNS)
            row[[Col.CENTRE_Y, Col.CENTRE_Z]] = cy[k, j], cz[k, j]
            if isinstance(s, Ellipse):
                row[Col.SHAPE] = Shape.ELLIPSE
                row[[Col.SIZE_A, Col.SIZE_B, Col.ANGLE]] = *s.semi_axes, s.angle
            else:
                row[Col.SIZE_A] = s.radius
            assert got[k, j] == pytest.approx(brute_gap(np.array([y[k], z[k]]), row, radius),
                                              abs=1e-9)
    assert np.any(got < 0) and np.any(got > 0)


# ----------------------------------------------------------------------------------------
# Riccati CLF

CLF_SETTINGS = [
    CLFSettings(),
    CLFSettings(gamma=1.0, q_pos=0.1, q_vel=0.2, r=0.1),  # position layer default
    CLFSettings(gamma=20.0, q_pos=1.0e6, q_vel=2.0e3, r=1.0),  # attitude layer default
    CLFSettings(gamma=0.3, q_pos=0.01, q_vel=30.0, r=7.0),
]


@pytest.mark.parametrize("settings", CLF_SETTINGS)
def test_riccati_solution_solves_the_care(settings: CLFSettings) -> None:
    p11, p12, p22 = care_double_integrator(settings.q_pos, settings.q_vel, settings.r)
    P = np.array([[p11, p12], [p12, p22]])
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    Q = np.diag([settings.q_pos, settings.q_vel])
    residual = A.T @ P + P @ A - P @ B @ B.T @ P / settings.r + Q
    assert np.max(np.abs(residual)) < 1e-9 * max(1.0, np.max(np.abs(Q)))
    assert np.all(np.linalg.eigvalsh(P) > 0)
    # the stabilising solution: the closed loop A - B Bᵀ P / r is Hurwitz
    assert np.all(np.linalg.eigvals(A - B @ B.T @ P / settings.r).real < 0)
    # closed form of the double integrator's CARE
    q12 = math.sqrt(settings.q_pos * settings.r)
    q22 = math.sqrt(settings.r * (settings.q_vel + 2 * q12))
    assert (p11, p12, p22) == pytest.approx((q12 * q22 / settings.r, q12, q22), rel=1e-9)
    oracle = RiccatiCLF(settings)
    assert (p11, p12, p22) == pytest.approx((oracle.p11, oracle.p12, oracle.p22), rel=1e-12)


@pytest.mark.parametrize("settings", CLF_SETTINGS)
def test_lqr_law_achieves_the_reported_rate(settings: CLFSettings) -> None:
    """With the package's Riccati matrix, the LQR law ``w = -(p₁₂e + p₂₂ė)/r`` makes
    ``V̇ <= -γ* V`` with the oracle's rate ``γ*``; the exact worst rate is the smallest
    generalised eigenvalue of ``(M, P)``, ``M = Q + P B Bᵀ P / r``, and it is attained."""
    rng = np.random.default_rng(700)
    clf = RiccatiCLF(settings)
    assert clf.lqr_rate > 0
    p11, p12, p22 = care_double_integrator(settings.q_pos, settings.q_vel, settings.r)
    P = np.array([[p11, p12], [p12, p22]])
    A2 = np.array([[0.0, 1.0], [0.0, 0.0]])
    B2 = np.array([[0.0], [1.0]])

    def rate(eta: Array) -> float:  # -V̇ / V per axis, V̇ = 2ηᵀP(Aη + Bw) from the definition
        w = -(p12 * eta[0] + p22 * eta[1]) / settings.r
        return float(-2 * eta @ P @ (A2 @ eta + B2[:, 0] * w) / (eta @ P @ eta))

    worst = np.inf
    for _ in range(2000):
        e, ed = rng.normal(size=2), rng.normal(size=2) * rng.uniform(0.01, 100)
        w = -(p12 * e + p22 * ed) / settings.r
        worst = min(worst, -clf.derivative(e, ed, w) / clf.value(e, ed))
        assert rate(np.array([e[0], ed[0]])) >= clf.lqr_rate * (1 - 1e-9)
    assert worst >= clf.lqr_rate * (1 - 1e-9)
    M = np.diag([settings.q_pos, settings.q_vel]) + P @ B2 @ B2.T @ P / settings.r
    values, vectors = eigh(M, P)
    assert values[0] >= clf.lqr_rate * (1 - 1e-9)
    assert rate(vectors[:, 0]) == pytest.approx(values[0], rel=1e-8)
    assert worst >= values[0] * (1 - 1e-9)


def qp_buffers(n_rows: int) -> Regions:
    """The regions of scratch arrays for ``n_rows`` barrier rows, floats NaN and ints -1."""
    floats, ints = scratch_sizes(n_rows)
    scratch_i = np.full(ints, -1, dtype=np.int64)
    scratch_i[0] = n_rows
    return Regions(*views(np.full(floats, np.nan), scratch_i))


def position_qp(x: Array, memory: Array, params: Array,
                flags: Array) -> tuple[int, int, float, Regions]:
    """``(n, m, V, buffers)`` of :func:`position.assemble` with no barrier rows."""
    buf = qp_buffers(0)
    n, m, V = position.assemble(x, memory, params, flags, 0, buf)
    return n, m, V, buf


def clf_params(settings: CLFSettings) -> tuple[Array, Array]:
    clf = RiccatiCLF(settings)  # the oracle's own CARE solve
    params = np.zeros(PARAM_SIZE)
    params[Param.CLF_P_POS], params[Param.CLF_P_CROSS], params[Param.CLF_P_VEL] = (
        clf.p11, clf.p12, clf.p22)
    params[Param.CLF_GAMMA] = settings.gamma
    params[Param.CLF_SLACK_WEIGHT] = 10.0
    params[Param.GRAVITY] = 9.81
    params[Param.TAN_MAX_TILT] = math.tan(0.6)
    params[Param.ACCEL_Z_MAX] = 12.0
    flags = np.zeros(FLAG_SIZE, dtype=np.int64)
    flags[Flag.SLACK_MODE] = SlackMode.NONE
    return params, flags


@pytest.mark.parametrize("settings", CLF_SETTINGS)
def test_position_clf_row_matches_finite_differences(settings: CLFSettings) -> None:
    rng = np.random.default_rng(800 + CLF_SETTINGS.index(settings))
    params, flags = clf_params(settings)
    clf = RiccatiCLF(settings)
    for _ in range(8):
        traj = Smooth(rng, 2, centre=5.0, spread=1.0)
        ref = Smooth(rng, 2, centre=5.0, spread=1.0)

        def memory_at(s: float, ref=ref) -> Array:
            memory = np.zeros(MEMORY_SIZE)
            memory[Memory.QP_SLACK_MODE] = SlackMode.NONE
            memory[Memory.REF_PY], memory[Memory.REF_PZ] = ref.x(s)
            memory[Memory.REF_VY], memory[Memory.REF_VZ] = ref.v(s)
            memory[Memory.REF_AY], memory[Memory.REF_AZ] = ref.a(s)
            return memory

        def lyapunov(s: float, traj=traj, memory_at=memory_at) -> float:
            return float(position_qp(traj.state(s), memory_at(s), params, flags)[2])

        for t in rng.uniform(0, 3, 4):
            n, m, V, buf = position_qp(traj.state(t), memory_at(t), params, flags)
            assert (n, m) == (3, 3)
            e, ed = traj.x(t) - ref.x(t), traj.v(t) - ref.v(t)
            assert clf.value(e, ed) == pytest.approx(V, rel=1e-12)
            assert buf.qp_row_kind[0] == RowKind.CLF and buf.qp_A[0, 2] == -1.0
            assert buf.qp_lower[0] == -math.inf
            a = traj.a(t)
            Vdot = float(ddt(lyapunov, t))
            # V̇ + γV <= δ is the row A[0] x <= upper[0]: A[0,:2] a - upper[0] == V̇ + γV
            lhs = float(buf.qp_A[0, :2] @ a - buf.qp_upper[0])
            rhs = Vdot + settings.gamma * V
            scale = abs(Vdot) + settings.gamma * abs(V) + 1.0
            assert abs(lhs - rhs) <= 1e-7 * scale
            # and it agrees with the oracle's derivative for the error acceleration a - a_ref
            assert Vdot == pytest.approx(clf.derivative(e, ed, a - ref.a(t)), rel=1e-6,
                                         abs=1e-7 * scale)


def test_position_tilt_cone_rows_are_the_cone() -> None:
    rng = np.random.default_rng(850)
    params, flags = clf_params(CLFSettings())
    memory = np.zeros(MEMORY_SIZE)
    _, m, _, buf = position_qp(np.zeros(6), memory, params, flags)
    tilt = buf.qp_row_kind[:m] == RowKind.TILT
    assert tilt.sum() == 2
    A, upper = buf.qp_A[:m][tilt], buf.qp_upper[:m][tilt]
    g, tan_max = params[Param.GRAVITY], params[Param.TAN_MAX_TILT]
    for _ in range(500):
        a = rng.uniform(-15, 15, 2)
        inside = abs(a[0]) <= tan_max * (a[1] + g)  # the thrust axis tilted by at most φ_max
        if abs(abs(a[0]) - tan_max * (a[1] + g)) < 1e-9:
            continue
        assert bool(np.all(A[:, :2] @ a <= upper)) == inside


def attitude_params(max_tilt: float, alpha: float, beta: float,
                    settings: CLFSettings) -> tuple[Array, Array]:
    clf = RiccatiCLF(settings)
    params = np.zeros(PARAM_SIZE)
    params[Param.MASS], params[Param.INERTIA], params[Param.ARM] = 0.3, 1e-5, 0.1
    params[Param.GRAVITY], params[Param.ROTOR_FORCE_MAX] = 9.81, 3.7
    params[Param.ROLL_P_POS], params[Param.ROLL_P_CROSS], params[Param.ROLL_P_VEL] = (
        clf.p11, clf.p12, clf.p22)
    params[Param.ROLL_GAMMA] = settings.gamma
    params[Param.ROLL_R] = settings.r
    params[Param.MOMENT_WEIGHT] = 0.01
    params[Param.ROLL_CLF_SLACK_WEIGHT] = params[Param.ROLL_CBF_SLACK_WEIGHT] = 1e4
    params[Param.TILT_ALPHA], params[Param.TILT_BETA] = alpha, beta
    params[Param.ROLL_MAX_TILT] = max_tilt
    flags = np.zeros(FLAG_SIZE, dtype=np.int64)
    flags[Flag.ATTITUDE_TILT] = 1
    flags[Flag.ATTITUDE_OBSTACLES] = 0
    return params, flags


def attitude_qp(x: Array, phi_d: float, params: Array,
                flags: Array) -> tuple[int, float, float, Regions]:
    """``(m, V, h_tilt, buffers)`` of :func:`attitude.assemble` with no barrier rows."""
    memory = np.zeros(MEMORY_SIZE)
    memory[Memory.U1D] = 2.9
    memory[Memory.PHI_D] = phi_d
    buf = qp_buffers(0)
    m, V, h_tilt = attitude.assemble(np.asarray(x, dtype=float), memory, params, flags, 0, buf)
    return m, V, h_tilt, buf


def roll_curve(rng: np.random.Generator) -> Smooth:
    """A smooth roll angle within about ±1 rad over [0, 3] s (no wrap of the roll error)."""
    phi = Smooth(rng, 1, centre=0.0, spread=0.3)
    phi.c *= np.array([[1.0], [0.2], [0.05], [0.01]])
    phi.A *= 0.3
    return phi


def roll_state(phi: Smooth, s: float) -> Array:
    return np.array([5.0, 0.0, 5.0, 0.0, float(phi.x(s)[0]), float(phi.v(s)[0])])


def test_attitude_tilt_barrier_row_matches_finite_differences() -> None:
    rng = np.random.default_rng(900)
    for _ in range(20):
        max_tilt = float(rng.uniform(0.1, 1.4))
        beta = float(rng.uniform(1, 60))
        alpha = float(rng.uniform(0.1, beta**2 / 4))
        params, flags = attitude_params(max_tilt, alpha, beta, CLFSettings())
        phi = Smooth(rng, 1, centre=0.0, spread=0.3)

        def h_of(s: float, phi=phi, params=params, flags=flags) -> float:
            return float(attitude_qp(roll_state(phi, s), 0.0, params, flags)[2])

        for t in rng.uniform(0, 3, 4):
            m, _, h, buf = attitude_qp(roll_state(phi, t), 0.0, params, flags)
            f, fdd = float(phi.x(t)[0]), float(phi.a(t)[0])
            assert h == pytest.approx(max_tilt**2 - f * f, rel=1e-14, abs=1e-14)
            rows = np.flatnonzero(buf.qp_row_kind[:m] == RowKind.TILT)
            assert rows.size == 1
            row, lower = buf.qp_A[rows[0]], buf.qp_lower[rows[0]]
            assert row[0] == 0.0 and row[2] == 0.0 and row[3] == 1.0  # μ and δ_CBF only
            assert buf.qp_upper[rows[0]] == math.inf
            mu = fdd * params[Param.INERTIA] / params[Param.ARM]
            hdot, hddot = float(ddt(h_of, t)), float(d2dt2(h_of, t))
            assert_condition(np.array(row[1] * mu - lower), np.array(hddot), np.array(hdot),
                             np.array(h), alpha, beta)
    # without the tilt barrier there is no tilt row
    flags[Flag.ATTITUDE_TILT] = 0
    m, _, _, buf = attitude_qp(np.zeros(6), 0.0, params, flags)
    assert not np.any(buf.qp_row_kind[:m] == RowKind.TILT)


@pytest.mark.parametrize("settings", CLF_SETTINGS)
def test_attitude_clf_row_matches_finite_differences(settings: CLFSettings) -> None:
    rng = np.random.default_rng(950 + CLF_SETTINGS.index(settings))
    params, flags = attitude_params(0.8, 400.0, 50.0, settings)
    clf = RiccatiCLF(settings)
    for _ in range(8):
        phi = roll_curve(rng)
        phi_d = float(rng.uniform(-0.5, 0.5))

        def lyapunov(s: float, phi=phi, phi_d=phi_d) -> float:
            return float(attitude_qp(roll_state(phi, s), phi_d, params, flags)[1])

        for t in rng.uniform(0, 3, 4):
            _, V, _, buf = attitude_qp(roll_state(phi, t), phi_d, params, flags)
            e, ed = phi.x(t) - phi_d, phi.v(t)
            assert clf.value(e, ed) == pytest.approx(V, rel=1e-12, abs=1e-300)
            assert buf.qp_row_kind[0] == RowKind.CLF and buf.qp_A[0, 2] == -1.0
            assert buf.qp_A[0, 0] == 0.0
            mu = float(phi.a(t)[0]) * params[Param.INERTIA] / params[Param.ARM]
            Vdot = float(ddt(lyapunov, t))
            lhs = float(buf.qp_A[0, 1] * mu - buf.qp_upper[0])
            rhs = Vdot + settings.gamma * V
            assert abs(lhs - rhs) <= 1e-7 * (abs(Vdot) + settings.gamma * abs(V) + 1.0)
            # the roll error is wrapped: a full turn more is the same attitude
            turned = roll_state(phi, t)
            turned[4] += 2 * math.pi
            assert attitude_qp(turned, phi_d, params, flags)[1] == pytest.approx(V, rel=1e-9)


def test_attitude_rotor_rows_are_the_rotor_limits() -> None:
    rng = np.random.default_rng(990)
    params, flags = attitude_params(0.8, 400.0, 50.0, CLFSettings())
    m, _, _, buf = attitude_qp(np.zeros(6), 0.0, params, flags)
    rotor = buf.qp_row_kind[:m] == RowKind.ROTOR
    A, lower, upper = buf.qp_A[:m][rotor], buf.qp_lower[:m][rotor], buf.qp_upper[:m][rotor]
    f_max = params[Param.ROTOR_FORCE_MAX]
    for _ in range(500):
        fl, fr = rng.uniform(-0.5 * f_max, 1.5 * f_max, 2)
        z = np.array([fl + fr, fr - fl])  # (u1, μ = u2 / l)
        ok = (0 <= fl <= f_max) and (0 <= fr <= f_max)
        assert bool(np.all((lower <= A[:, :2] @ z) & (A[:, :2] @ z <= upper))) == ok
