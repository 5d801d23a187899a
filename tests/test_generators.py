"""Seeded random fields: repeatable, the requested size, inside the arena, and never on top
of the start or the goal (moving obstacles: anywhere along their path)."""

from __future__ import annotations

import numpy as np
import pytest

from quadcbf.errors import QuadcbfError
from quadcbf.scenarios import Scenario
from quadcbf.scenarios import generate
from quadcbf.scenarios import resolve
from quadcbf.scenarios import validate
from quadcbf.scenarios.builder import make_obstacles


def field(kind: str, count: int, seed: int, **extra: object) -> Scenario:
    return validate(
        {
            "seed": seed,
            "start": [1.0, 1.0],
            "goal": [9.0, 9.0],
            "duration": 20.0,
            "random_obstacles": {"kind": kind, "count": count, **extra},
        }
    )


@pytest.mark.parametrize("kind", ["sparse", "dense", "dynamic"])
def test_same_seed_same_field_other_seed_other_field(kind: str) -> None:
    a = generate(field(kind, 8, 3))
    assert a == generate(field(kind, 8, 3))
    assert a != generate(field(kind, 8, 4))
    assert len(a) == 8


@pytest.mark.parametrize("kind", ["sparse", "dense", "dynamic"])
def test_start_and_goal_are_never_inside_an_obstacle(kind: str) -> None:
    clearance = 0.4
    for seed in range(25):
        sc = resolve(field(kind, 12, seed, clearance=clearance))
        obstacles = make_obstacles(sc)
        r_v = sc.vehicle.collision_radius
        # sample each motion over a long time: a moving obstacle's whole path counts
        for t in np.linspace(0.0, 120.0, 601):
            snap = obstacles.at(float(t))
            for point in (sc.start, sc.goal):
                gap = np.linalg.norm(snap.position - np.array(point), axis=1) - snap.radius - r_v
                assert gap.min() >= clearance - 1e-9, (kind, seed, t, point, gap.min())
            if kind != "dynamic":
                break


@pytest.mark.parametrize("kind", ["sparse", "dense", "dynamic"])
def test_obstacles_stay_inside_the_arena_or_cross_it(kind: str) -> None:
    from quadcbf.scenarios.schema import ConstantVelocityMotion

    crossings = 0
    for seed in range(10):
        sc = resolve(field(kind, 10, seed))
        obstacles = make_obstacles(sc)
        crossing = np.array(
            [isinstance(o.motion, ConstantVelocityMotion) for o in sc.obstacles], dtype=bool
        )
        crossings += int(crossing.sum())
        inside_once = np.zeros(len(sc.obstacles), dtype=bool)
        for t in np.linspace(0.0, 60.0, 241):
            snap = obstacles.at(float(t))
            lo = snap.position - snap.radius[:, None]
            hi = snap.position + snap.radius[:, None]
            inside = (lo.min(axis=1) >= -1e-9) & (hi.max(axis=1) <= 10.0 + 1e-9)
            # sweeps and static discs never leave; a crossing passes through
            assert np.all(inside[~crossing]), (kind, seed, t)
            inside_once |= inside
        assert inside_once.all(), (kind, seed)
    if kind == "dynamic":
        assert crossings > 0


def test_static_fields_keep_their_spacing() -> None:
    for kind in ("sparse", "dense"):
        obs = generate(field(kind, 10, 1, spacing=0.3))
        c = np.array([o.position for o in obs])
        r = np.array([o.radius for o in obs])
        d = np.linalg.norm(c[:, None] - c[None, :], axis=2) - r[:, None] - r[None, :]
        np.fill_diagonal(d, np.inf)
        assert d.min() >= 0.3 - 1e-9


def test_dense_fields_are_in_the_corridor() -> None:
    obs = generate(field("dense", 12, 2, corridor_width=3.0))
    c = np.array([o.position for o in obs])
    # distance to the line y = z through start and goal
    assert np.max(np.abs(c[:, 0] - c[:, 1]) / np.sqrt(2)) <= 1.5 + 1e-9


def test_dynamic_speeds_are_in_range() -> None:
    sc = resolve(field("dynamic", 10, 5, speed=[0.4, 0.9]))
    obstacles = make_obstacles(sc)
    speeds = np.max(
        [np.linalg.norm(obstacles.at(float(t)).velocity, axis=1) for t in np.linspace(0, 30, 301)],
        axis=0,
    )
    assert np.all(speeds <= 0.9 + 1e-9) and np.all(speeds >= 0.4 * 0.99)


def test_the_field_does_not_depend_on_duration_or_controller() -> None:
    a = generate(field("dynamic", 8, 7))
    b = generate(
        validate(
            {
                **field("dynamic", 8, 7).model_dump(),
                "duration": 5.0,
                "controller": {"position": {"safety_margin": 0.3}},
            }
        )
    )
    assert a == b


def test_an_impossible_field_is_a_clear_error() -> None:
    with pytest.raises(QuadcbfError, match=r"random_obstacles.count: could not place"):
        generate(field("sparse", 500, 0, radius=[0.5, 0.6]))


def _sweep_on_the_whole_path(rng, speed, box, radius, keep):  # type: ignore[no-untyped-def]
    """The sweep draw checked on its sampled path as a (200, 2) array, every sample
    against the box and every keep-out: the reference for ``generators._sweep``."""
    from quadcbf.scenarios import generators
    from quadcbf.scenarios.schema import SinusoidMotion

    y0, y1, z0, z1 = box
    heading = rng.uniform(0, np.pi)
    amp = rng.uniform(1.0, 3.0)
    centre = np.array([rng.uniform(y0, y1), rng.uniform(z0, z1)])
    d = np.array([np.cos(heading), np.sin(heading)])
    phase = rng.uniform(0, 2 * np.pi)
    path = centre[None, :] + np.outer(generators._PERIOD_SINE, amp * d)
    if not (np.all(path[:, 0] >= y0) and np.all(path[:, 0] <= y1)
            and np.all(path[:, 1] >= z0) and np.all(path[:, 1] <= z1)):
        return None
    for p, m in keep:
        if np.min(np.linalg.norm(path - p[None, :], axis=1)) < radius + m:
            return None
    omega = speed / amp
    return SinusoidMotion(kind="sinusoid", center=(float(centre[0]), float(centre[1])),
                          amplitude=(float(amp * d[0]), float(amp * d[1])),
                          omega=(omega, omega), phase=(phase, phase))


def test_sweep_draws_equal_the_whole_path_check(monkeypatch: pytest.MonkeyPatch) -> None:
    # the draw tests the box on the path's extreme samples and the keep-outs on the path's
    # two coordinates: the same decisions, bit for bit, as testing every sample of the path
    from quadcbf.scenarios import generators

    cases = [field("dynamic", 12, seed, clearance=1.5, speed=[0.2, 1.2]) for seed in range(40)]
    ours = [generate(s) for s in cases]
    with monkeypatch.context() as patch:
        patch.setattr(generators, "_sweep", _sweep_on_the_whole_path)
        theirs = [generate(s) for s in cases]
    assert ours == theirs
    sweeps = sum(o.motion is not None and o.motion.kind == "sinusoid" for f in ours for o in f)
    assert sweeps > 100  # the sweeps were drawn (and rejected: 40 fields of a small arena)
