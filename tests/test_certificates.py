"""Barrier and Lyapunov certificates checked along random smooth trajectories against
finite differences in time, and against their own definitions (DESIGN §1)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from quadcbf.certificates import (
    RiccatiCLF,
    obstacle_barriers,
    stack_barriers,
    tilt_barrier,
    wall_barriers,
)
from quadcbf.certificates.cbf import OBSTACLE, WALL
from quadcbf.settings import CLFSettings
from quadcbf.world import (
    Arena,
    ConstantVelocity,
    Motion,
    ObstacleSnapshot,
    Sinusoid,
    Static,
    Waypoints,
)

EPS = 1e-3  # step of the five-point stencil: truncation O(ε⁴), rounding O(1e-16/ε)


def ddt(f: Callable[[float], np.ndarray], t: float, eps: float = EPS) -> np.ndarray:
    """Fourth-order central difference ``(-f(t+2ε) + 8f(t+ε) - 8f(t-ε) + f(t-2ε)) / 12ε``."""
    return (
        -np.asarray(f(t + 2 * eps))
        + 8 * np.asarray(f(t + eps))
        - 8 * np.asarray(f(t - eps))
        + np.asarray(f(t - 2 * eps))
    ) / (12 * eps)


def assert_derivative(fd: np.ndarray, analytic: np.ndarray, scale: float) -> None:
    """A finite difference matches an analytic derivative to ~1e-7 of the problem's scale."""
    np.testing.assert_allclose(fd, analytic, rtol=1e-7, atol=1e-7 * (1.0 + scale))


class Smooth:
    """A random smooth curve in R^k: cubic plus a sinusoid per axis, with exact ẋ and ẍ."""

    def __init__(self, rng: np.random.Generator, k: int, centre: float, spread: float) -> None:
        self.c = rng.normal(0.0, 1.0, (4, k)) * np.array([[spread], [1.0], [0.5], [0.2]])
        self.c[0] += centre
        self.A = rng.uniform(0.0, 1.0, k)
        self.w = rng.uniform(0.5, 3.0, k)
        self.psi = rng.uniform(0.0, 2 * math.pi, k)

    def x(self, t: float) -> np.ndarray:
        c = self.c
        return c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3 + self.A * np.sin(self.w * t + self.psi)

    def v(self, t: float) -> np.ndarray:
        c = self.c
        wave = self.A * self.w * np.cos(self.w * t + self.psi)
        return c[1] + 2 * c[2] * t + 3 * c[3] * t**2 + wave

    def a(self, t: float) -> np.ndarray:
        c = self.c
        return 2 * c[2] + 6 * c[3] * t - self.A * self.w**2 * np.sin(self.w * t + self.psi)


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
    """``n`` random times in [0, 3] s at which every motion is smooth over the stencil."""
    times: list[float] = []
    for _ in range(100 * n):
        t = float(rng.uniform(0.0, 3.0))
        if all(inside_segment(m, t, 3 * EPS) for m in motions):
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
    for m in (Static(o0), cv, wp, Sinusoid(o0, v, np.ones(2))):
        o, od, odd = m.state(1.0)
        o[:] = od[:] = odd[:] = 99.0  # a caller scribbling on the answer
        assert not np.any(m.state(1.0)[0] == 99.0)


# ----------------------------------------------------------------------------------------
# obstacle barriers


def snapshot(motions: list[Motion], radii: np.ndarray, t: float) -> ObstacleSnapshot:
    states = [m.state(t) for m in motions]
    return ObstacleSnapshot(
        np.array([s[0] for s in states]),
        np.array([s[1] for s in states]),
        np.array([s[2] for s in states]),
        radii,
    )


@pytest.mark.parametrize("kind", KINDS)
def test_obstacle_barrier_derivatives_and_row(kind: str) -> None:
    rng = np.random.default_rng(100 + KINDS.index(kind))
    for _ in range(8):
        n = int(rng.integers(1, 6))
        motions = [random_motion(kind, rng) for _ in range(n)]
        radii = rng.uniform(0.1, 1.0, n)
        inflation = float(rng.uniform(0.0, 0.3))
        beta = float(rng.uniform(1.0, 8.0))
        alpha = float(rng.uniform(0.1, beta**2 / 4))
        traj = Smooth(rng, 2, centre=5.0, spread=2.0)

        def rows(s: float, motions=motions, radii=radii, inflation=inflation, traj=traj,
                 alpha=alpha, beta=beta):
            return obstacle_barriers(
                traj.x(s), traj.v(s), snapshot(motions, radii, s), inflation, alpha, beta
            )

        for t in sample_times(motions, rng, 10):
            r = rows(t)
            p, v, a = traj.x(t), traj.v(t), traj.a(t)
            snap = snapshot(motions, radii, t)
            d = p - snap.position
            w = v - snap.velocity
            R = radii + inflation
            h = np.sum(d * d, axis=1) - R**2
            scale = float(np.max(np.abs(h)))
            np.testing.assert_allclose(r.h, h, rtol=1e-13, atol=1e-13 * scale)
            assert_derivative(ddt(lambda s, rows=rows: rows(s).h, t), r.hdot, scale)
            # ḧ from the barrier's definition, checked against the time derivative of ḣ
            hddot = 2 * np.sum(w * w, axis=1) + 2 * np.sum(d * (a - snap.acceleration), axis=1)
            assert_derivative(ddt(lambda s, rows=rows: rows(s).hdot, t), hddot, scale)
            # the row G a >= c is ḧ + βḣ + αh >= 0: G a - c == ḧ + βḣ + αh
            lhs = r.G @ a - r.c
            rhs = hddot + beta * r.hdot + alpha * r.h
            np.testing.assert_allclose(lhs, rhs, rtol=1e-12, atol=1e-12 * (1 + np.abs(rhs).max()))
            np.testing.assert_array_equal(r.kind, np.full(n, OBSTACLE))
            np.testing.assert_array_equal(r.index, np.arange(n))
            assert r.count == n and r.G.shape == (n, 2)


@pytest.mark.parametrize("kind", KINDS)
def test_time_invariant_barrier_freezes_the_obstacle(kind: str) -> None:
    rng = np.random.default_rng(200 + KINDS.index(kind))
    alpha, beta = 3.0, 4.0
    for _ in range(8):
        n = int(rng.integers(1, 6))
        motions = [random_motion(kind, rng) for _ in range(n)]
        radii = rng.uniform(0.1, 1.0, n)
        traj = Smooth(rng, 2, centre=5.0, spread=2.0)
        t = sample_times(motions, rng, 1)[0]
        snap = snapshot(motions, radii, t)
        p, v, a = traj.x(t), traj.v(t), traj.a(t)
        tv = obstacle_barriers(p, v, snap, 0.15, alpha, beta, time_varying=True)
        ti = obstacle_barriers(p, v, snap, 0.15, alpha, beta, time_varying=False)
        np.testing.assert_array_equal(ti.h, tv.h)
        np.testing.assert_array_equal(ti.G, tv.G)

        # the baseline is the time-varying barrier of an obstacle frozen where it is now
        frozen = ObstacleSnapshot(snap.position, np.zeros((n, 2)), np.zeros((n, 2)), radii)

        def h_frozen(s: float, frozen=frozen, traj=traj):
            return obstacle_barriers(traj.x(s), traj.v(s), frozen, 0.15, alpha, beta).h

        scale = float(np.max(np.abs(ti.h)))
        assert_derivative(ddt(h_frozen, t), ti.hdot, scale)
        d = p - snap.position
        hddot_frozen = 2 * float(v @ v) + 2 * d @ a
        np.testing.assert_allclose(
            ti.G @ a - ti.c, hddot_frozen + beta * ti.hdot + alpha * ti.h, rtol=1e-12,
            atol=1e-12 * (1 + scale + np.abs(hddot_frozen).max()),
        )
        if kind == "static":
            np.testing.assert_array_equal(ti.hdot, tv.hdot)
            np.testing.assert_array_equal(ti.c, tv.c)
        else:
            # ḣ misses -2dᵀȯ; c also misses the |ȯ|² and ö terms
            np.testing.assert_allclose(
                ti.hdot - tv.hdot, 2 * np.sum(d * snap.velocity, axis=1), rtol=1e-10, atol=1e-10
            )
            assert np.all(np.abs(ti.c - tv.c) > 1e-9)


# ----------------------------------------------------------------------------------------
# walls


def test_wall_barrier_derivatives_and_row() -> None:
    rng = np.random.default_rng(300)
    for _ in range(20):
        y0, z0 = rng.uniform(-2, 1, 2)
        arena = Arena(y0, y0 + rng.uniform(5, 15), z0, z0 + rng.uniform(5, 15))
        inflation = float(rng.uniform(0, 0.3))
        beta = float(rng.uniform(1, 8))
        alpha = float(rng.uniform(0.1, beta**2 / 4))
        traj = Smooth(rng, 2, centre=4.0, spread=1.0)

        def rows(s: float, traj=traj, arena=arena, inflation=inflation, alpha=alpha, beta=beta):
            return wall_barriers(traj.x(s), traj.v(s), arena, inflation, alpha, beta)

        for t in rng.uniform(0, 5, 5):
            r = rows(t)
            p, a = traj.x(t), traj.a(t)
            h = np.array(
                [p[0] - arena.y_min, arena.y_max - p[0], p[1] - arena.z_min, arena.z_max - p[1]]
            ) - inflation
            np.testing.assert_allclose(r.h, h, rtol=1e-13, atol=1e-13)
            scale = float(np.max(np.abs(h)))
            assert_derivative(ddt(lambda s, rows=rows: rows(s).h, t), r.hdot, scale)
            hddot = np.array([a[0], -a[0], a[1], -a[1]])
            assert_derivative(ddt(lambda s, rows=rows: rows(s).hdot, t), hddot, scale)
            np.testing.assert_allclose(
                r.G @ a - r.c, hddot + beta * r.hdot + alpha * r.h, rtol=1e-12,
                atol=1e-12 * (1 + scale),
            )
            np.testing.assert_array_equal(r.kind, np.full(4, WALL))


def test_stack_barriers_keeps_rows_in_order() -> None:
    rng = np.random.default_rng(301)
    snap = ObstacleSnapshot(
        rng.uniform(0, 10, (3, 2)), rng.normal(size=(3, 2)), rng.normal(size=(3, 2)),
        rng.uniform(0.2, 1, 3),
    )
    p, v = rng.uniform(1, 9, 2), rng.normal(size=2)
    obs = obstacle_barriers(p, v, snap, 0.1, 3.0, 4.0)
    walls = wall_barriers(p, v, Arena(), 0.1, 3.0, 4.0)
    both = stack_barriers(obs, walls)
    assert both.count == 7
    np.testing.assert_array_equal(both.c, np.concatenate([obs.c, walls.c]))
    np.testing.assert_array_equal(both.G, np.vstack([obs.G, walls.G]))
    np.testing.assert_array_equal(both.kind, [0, 0, 0, 1, 1, 1, 1])
    np.testing.assert_array_equal(both.index, [0, 1, 2, 0, 1, 2, 3])
    empty = stack_barriers()
    assert empty.count == 0 and empty.G.shape == (0, 2)


# ----------------------------------------------------------------------------------------
# tilt


def test_tilt_barrier_derivatives_and_row() -> None:
    rng = np.random.default_rng(400)
    for _ in range(30):
        max_tilt = float(rng.uniform(0.1, 1.4))
        beta = float(rng.uniform(1, 60))
        alpha = float(rng.uniform(0.1, beta**2 / 4))
        phi = Smooth(rng, 1, centre=0.0, spread=0.3)

        def tb(s: float, phi=phi, max_tilt=max_tilt, alpha=alpha, beta=beta):
            return tilt_barrier(float(phi.x(s)[0]), float(phi.v(s)[0]), max_tilt, alpha, beta)

        for t in rng.uniform(0, 3, 5):
            b = tb(t)
            f, fd, fdd = float(phi.x(t)[0]), float(phi.v(t)[0]), float(phi.a(t)[0])
            assert b.h == pytest.approx(max_tilt**2 - f * f, rel=1e-14, abs=1e-14)
            scale = abs(b.h) + f * f
            assert_derivative(ddt(lambda s, tb=tb: tb(s).h, t), np.array(b.hdot), scale)
            hddot = -2 * fd * fd - 2 * f * fdd
            assert_derivative(ddt(lambda s, tb=tb: tb(s).hdot, t), np.array(hddot), scale)
            rhs = hddot + beta * b.hdot + alpha * b.h
            assert b.g * fdd - b.c == pytest.approx(rhs, rel=1e-12, abs=1e-12 * (1 + abs(rhs)))


# ----------------------------------------------------------------------------------------
# Riccati CLF

CLF_SETTINGS = [
    CLFSettings(),
    CLFSettings(gamma=1.0, q_pos=1.0, q_vel=2.0, r=1.0),  # position layer default
    CLFSettings(gamma=20.0, q_pos=1.0e6, q_vel=2.0e3, r=1.0),  # attitude layer default
    CLFSettings(gamma=0.3, q_pos=0.01, q_vel=30.0, r=7.0),
]


@pytest.mark.parametrize("settings", CLF_SETTINGS)
def test_riccati_solution_solves_the_care(settings: CLFSettings) -> None:
    clf = RiccatiCLF(settings)
    P = clf.P2
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    Q = np.diag([settings.q_pos, settings.q_vel])
    residual = A.T @ P + P @ A - P @ B @ B.T @ P / settings.r + Q
    assert np.max(np.abs(residual)) < 1e-9 * max(1.0, np.max(np.abs(Q)))
    np.testing.assert_allclose(P, P.T, rtol=0, atol=1e-12 * np.max(np.abs(P)))
    assert np.all(np.linalg.eigvalsh(P) > 0)
    # closed form of the double integrator's CARE
    p12 = math.sqrt(settings.q_pos * settings.r)
    p22 = math.sqrt(settings.r * (settings.q_vel + 2 * p12))
    p11 = p12 * p22 / settings.r
    assert (clf.p11, clf.p12, clf.p22) == pytest.approx((p11, p12, p22), rel=1e-9)


@pytest.mark.parametrize("settings", CLF_SETTINGS)
@pytest.mark.parametrize("k", [1, 2, 3])
def test_clf_derivative_and_constraint(settings: CLFSettings, k: int) -> None:
    rng = np.random.default_rng(500 + k)
    clf = RiccatiCLF(settings)
    P = np.kron(clf.P2, np.eye(k))
    for _ in range(10):
        err = Smooth(rng, k, centre=0.0, spread=1.0)

        def lyapunov(s: float, err=err) -> float:
            return clf.value(err.x(s), err.v(s))

        for t in rng.uniform(0, 3, 4):
            e, ed, w = err.x(t), err.v(t), err.a(t)
            eta = np.concatenate([e, ed])
            value = clf.value(e, ed)
            assert value == pytest.approx(float(eta @ P @ eta), rel=1e-12)
            Vdot = clf.derivative(e, ed, w)
            scale = abs(value)
            assert_derivative(ddt(lyapunov, t), np.array(Vdot), scale)
            con = clf.constraint(e, ed)
            assert value == pytest.approx(con.V, rel=1e-14)
            lhs = float(con.L @ w) - con.c
            rhs = Vdot + settings.gamma * value
            assert lhs == pytest.approx(rhs, rel=1e-11, abs=1e-11 * (1 + abs(Vdot) + scale))


@pytest.mark.parametrize("settings", CLF_SETTINGS)
def test_lqr_law_achieves_the_reported_rate(settings: CLFSettings) -> None:
    rng = np.random.default_rng(600)
    clf = RiccatiCLF(settings)
    assert clf.lqr_rate > 0
    worst = np.inf
    for _ in range(2000):
        e, ed = rng.normal(size=2), rng.normal(size=2) * rng.uniform(0.01, 100)
        w = -(clf.p12 * e + clf.p22 * ed) / settings.r
        worst = min(worst, -clf.derivative(e, ed, w) / clf.value(e, ed))
    assert worst >= clf.lqr_rate * (1 - 1e-9)
