"""Seeded random obstacle fields: sparse, dense and dynamic (rejection sampling).

Each generator is a pure function of the scenario and its seed: the same seed gives the
same field, bit for bit. No obstacle comes within ``clearance`` of the start or the goal,
for a moving obstacle at any sampled instant of the flight.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from quadcbf.errors import QuadcbfError
from quadcbf.scenarios.schema import (
    ConstantVelocityMotion,
    ObstacleSpec,
    RandomField,
    Scenario,
    SinusoidMotion,
)

MAX_TRIES = 20000
CROSS_LEAD = 15.0  # s: how long before reaching its arena point a crossing obstacle starts


def _place(field: RandomField, draw: Callable[[], ObstacleSpec | None]) -> list[ObstacleSpec]:
    """Call ``draw`` (one rejection-sampling attempt: an obstacle or ``None``) until the
    field has ``field.count`` obstacles, or fail after ``MAX_TRIES`` attempts."""
    out: list[ObstacleSpec] = []
    for _ in range(MAX_TRIES):
        if len(out) >= field.count:
            return out
        spec = draw()
        if spec is not None:
            out.append(spec)
    if len(out) >= field.count:
        return out
    raise QuadcbfError(
        f"random_obstacles.count: could not place {field.count} {field.kind} obstacles "
        f"(placed {len(out)}); lower the count, the radius or the clearance"
    )


def _keepout(scenario: Scenario, field: RandomField) -> list[tuple[np.ndarray, float]]:
    """Discs around the start and goal that no obstacle may enter: the vehicle's radius plus
    the field's ``clearance`` (no controller setting shapes the field)."""
    margin = scenario.vehicle.collision_radius + field.clearance
    return [(np.array(scenario.start), margin), (np.array(scenario.goal), margin)]


def _arena_box(scenario: Scenario, inset: float) -> tuple[float, float, float, float]:
    a = scenario.arena
    return a.y_min + inset, a.y_max - inset, a.z_min + inset, a.z_max - inset


def _static_field(
    scenario: Scenario, field: RandomField, rng: np.random.Generator
) -> list[ObstacleSpec]:
    keep = _keepout(scenario, field)
    start, goal = np.array(scenario.start), np.array(scenario.goal)
    axis = goal - start
    length = float(np.linalg.norm(axis))
    unit = axis / length if length > 0 else np.array([1.0, 0.0])
    normal = np.array([-unit[1], unit[0]])
    placed: list[tuple[np.ndarray, float]] = []

    def draw() -> ObstacleSpec | None:
        radius = float(rng.uniform(*field.radius))
        y0, y1, z0, z1 = _arena_box(scenario, radius)
        if y1 <= y0 or z1 <= z0:
            return None
        if field.kind == "dense":
            s = rng.uniform(0.15, 0.85) * length
            w = rng.uniform(-0.5, 0.5) * field.corridor_width
            c = start + s * unit + w * normal
            if not (y0 <= c[0] <= y1 and z0 <= c[1] <= z1):
                return None
        else:
            c = np.array([rng.uniform(y0, y1), rng.uniform(z0, z1)])
        if any(np.linalg.norm(c - p) < radius + m for p, m in keep):
            return None
        if any(np.linalg.norm(c - q) < radius + rq + field.spacing for q, rq in placed):
            return None
        placed.append((c, radius))
        return ObstacleSpec(radius=radius, position=(float(c[0]), float(c[1])))

    return _place(field, draw)


def _dynamic_field(
    scenario: Scenario, field: RandomField, rng: np.random.Generator
) -> list[ObstacleSpec]:
    keep = _keepout(scenario, field)

    def draw() -> ObstacleSpec | None:
        radius = float(rng.uniform(*field.radius))
        speed = float(rng.uniform(*field.speed))
        y0, y1, z0, z1 = _arena_box(scenario, radius)
        if y1 <= y0 or z1 <= z0:
            return None
        if rng.uniform() < 0.5:
            # a sinusoidal sweep along a random direction, peak speed = speed
            heading = rng.uniform(0, math.pi)
            amp = rng.uniform(1.0, 3.0)
            centre = np.array([rng.uniform(y0, y1), rng.uniform(z0, z1)])
            d = np.array([math.cos(heading), math.sin(heading)])
            omega = speed / amp
            phase = rng.uniform(0, 2 * math.pi)
            spec = ObstacleSpec(
                radius=radius,
                motion=SinusoidMotion(
                    kind="sinusoid",
                    center=(float(centre[0]), float(centre[1])),
                    amplitude=(float(amp * d[0]), float(amp * d[1])),
                    omega=(omega, omega),
                    phase=(phase, phase),
                ),
            )
            # its whole path: one period, whatever the scenario's duration
            path = centre[None, :] + np.outer(np.sin(np.linspace(0, 2 * math.pi, 200)), amp * d)
        else:
            # a crossing: constant velocity along a random line through the arena, first
            # seen up to CROSS_LEAD seconds before it reaches a random point of the arena
            heading = rng.uniform(0, 2 * math.pi)
            d = np.array([math.cos(heading), math.sin(heading)])
            through = np.array([rng.uniform(y0, y1), rng.uniform(z0, z1)])
            lead = rng.uniform(0.0, CROSS_LEAD)
            p0 = through - d * speed * lead
            spec = ObstacleSpec(
                radius=radius,
                motion=ConstantVelocityMotion(
                    kind="constant_velocity",
                    position=(float(p0[0]), float(p0[1])),
                    velocity=(float(speed * d[0]), float(speed * d[1])),
                ),
            )
            # the line's closest approach to the start and the goal is what matters
            for p, m in keep:
                off = p - through
                if abs(off[0] * d[1] - off[1] * d[0]) < radius + m:
                    return None
            return spec
        if not (
            np.all(path[:, 0] >= y0)
            and np.all(path[:, 0] <= y1)
            and np.all(path[:, 1] >= z0)
            and np.all(path[:, 1] <= z1)
        ):
            return None
        if any(np.min(np.linalg.norm(path - p[None, :], axis=1)) < radius + m for p, m in keep):
            return None
        return spec

    return _place(field, draw)


def generate(scenario: Scenario) -> list[ObstacleSpec]:
    """The random obstacles of ``scenario.random_obstacles`` drawn with ``scenario.seed``."""
    field = scenario.random_obstacles
    if field is None:
        return []
    rng = np.random.default_rng(scenario.seed)
    if field.kind == "dynamic":
        return _dynamic_field(scenario, field, rng)
    return _static_field(scenario, field, rng)


def resolve(scenario: Scenario) -> Scenario:
    """The scenario with its random field expanded into explicit obstacles (``seed`` kept),
    so that the resolved file alone reproduces the run."""
    if scenario.random_obstacles is None:
        return scenario
    extra = generate(scenario)
    data = scenario.model_dump()
    data["obstacles"] = [o.model_dump() for o in scenario.obstacles] + [
        o.model_dump() for o in extra
    ]
    data["random_obstacles"] = None
    return Scenario.model_validate(data)
