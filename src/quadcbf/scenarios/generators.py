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
from quadcbf.scenarios.schema import ConstantVelocityMotion
from quadcbf.scenarios.schema import MapSpec
from quadcbf.scenarios.schema import ObstacleSpec
from quadcbf.scenarios.schema import RandomField
from quadcbf.scenarios.schema import Scenario
from quadcbf.scenarios.schema import SinusoidMotion

MAX_TRIES = 20000  # rejection-sampling attempts per field, at least (see _tries)
TRIES_PER_OBSTACLE = 20  # ... and per obstacle asked for, for large fields
CROSS_LEAD = 15.0  # s: how long before reaching its arena point a crossing obstacle starts

#: ``sin`` at 200 instants of one period: where a sinusoidal sweep's path is checked
_PERIOD_SINE = np.sin(np.linspace(0, 2 * math.pi, 200))
_SINE_MIN, _SINE_MAX = float(_PERIOD_SINE.min()), float(_PERIOD_SINE.max())

#: a box ``(y_min, y_max, z_min, z_max)`` (m)
Box = tuple[float, float, float, float]
#: discs ``(centre, radius)`` no obstacle may enter
KeepOut = list[tuple[np.ndarray, float]]
#: one rejection-sampling attempt: an obstacle, or ``None`` where the draw is rejected
Draw = Callable[[], ObstacleSpec | None]


def _place(field: RandomField, draw: Draw) -> list[ObstacleSpec]:
    """Call ``draw`` (one rejection-sampling attempt: an obstacle or ``None``) until the
    field has ``field.count`` obstacles, or fail after ``MAX_TRIES`` attempts."""
    out: list[ObstacleSpec] = []
    for _ in range(max(MAX_TRIES, TRIES_PER_OBSTACLE * field.count)):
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


class _Placed:
    """The discs placed so far, hashed into square cells of side ``cell`` (at least the
    largest centre distance that can clash), so that a draw is checked against the discs of
    its 3 × 3 cells only: the same test as against every disc, in the same arithmetic."""

    def __init__(self, cell: float) -> None:
        self.cell = max(cell, 1e-9)
        self.cells: dict[tuple[int, int], list[tuple[np.ndarray, float]]] = {}

    def _key(self, c: np.ndarray) -> tuple[int, int]:
        return math.floor(float(c[0]) / self.cell), math.floor(float(c[1]) / self.cell)

    def clashes(self, c: np.ndarray, radius: float, spacing: float) -> bool:
        ky, kz = self._key(c)
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                for q, rq in self.cells.get((ky + dy, kz + dz), ()):
                    if np.linalg.norm(c - q) < radius + rq + spacing:
                        return True
        return False

    def add(self, c: np.ndarray, radius: float) -> None:
        self.cells.setdefault(self._key(c), []).append((c, radius))


def _keepout(scenario: Scenario, field: RandomField) -> KeepOut:
    """Discs around the start and goal that no obstacle may enter: the vehicle's radius plus
    the field's ``clearance`` (no controller setting shapes the field)."""
    margin = scenario.vehicle.collision_radius + field.clearance
    return [(np.array(scenario.start), margin), (np.array(scenario.goal), margin)]


def _pair(v: np.ndarray) -> tuple[float, float]:
    """The first two entries of ``v`` as a pair of Python floats (a schema ``Vec2``)."""
    return float(v[0]), float(v[1])


def _arena_box(scenario: Scenario, inset: float) -> Box:
    """The arena shrunk by ``inset`` on every side."""
    a = scenario.arena
    return a.y_min + inset, a.y_max - inset, a.z_min + inset, a.z_max - inset


def _static_draw(
    scenario: Scenario, field: RandomField, rng: np.random.Generator, keep: KeepOut
) -> Draw:
    """One attempt at a static (sparse or dense) obstacle outside ``keep``."""
    start, goal = np.array(scenario.start), np.array(scenario.goal)
    axis = goal - start
    length = float(np.linalg.norm(axis))
    unit = axis / length if length > 0 else np.array([1.0, 0.0])
    normal = np.array([-unit[1], unit[0]])
    placed = _Placed(field.radius[1] * 2.0 + field.spacing)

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
        if placed.clashes(c, radius, field.spacing):
            return None
        placed.add(c, radius)
        return ObstacleSpec(radius=radius, position=_pair(c))

    return draw


def _sweep(rng: np.random.Generator, speed: float, box: Box, radius: float,
           keep: KeepOut) -> SinusoidMotion | None:
    """One draw of a sinusoidal sweep along a random direction at peak ``speed``; ``None``
    where its whole path (one period) leaves ``box`` or comes within the keep-out."""
    y0, y1, z0, z1 = box
    heading = rng.uniform(0, math.pi)
    amp = rng.uniform(1.0, 3.0)
    centre = np.array([rng.uniform(y0, y1), rng.uniform(z0, z1)])
    d = np.array([math.cos(heading), math.sin(heading)])
    omega = speed / amp
    phase = rng.uniform(0, 2 * math.pi)
    # its whole path: one period, whatever the scenario's duration, sampled at
    # centre + sin(θ_k) (amp d); rounding is monotone, so each axis's extremes are those of
    # the extreme samples of sin, the same numbers as the samples' own min and max
    sweep = amp * d
    for axis, (lo, hi) in enumerate(((y0, y1), (z0, z1))):
        ends = (centre[axis] + _SINE_MIN * sweep[axis], centre[axis] + _SINE_MAX * sweep[axis])
        if min(ends) < lo or max(ends) > hi:
            return None
    path_y = centre[0] + _PERIOD_SINE * sweep[0]
    path_z = centre[1] + _PERIOD_SINE * sweep[1]
    for p, m in keep:
        dy, dz = path_y - p[0], path_z - p[1]
        if float(np.min(np.sqrt(dy * dy + dz * dz))) < radius + m:
            return None
    return SinusoidMotion(
        kind="sinusoid",
        center=_pair(centre),
        amplitude=_pair(amp * d),
        omega=(omega, omega),
        phase=(phase, phase),
    )


def _crossing(rng: np.random.Generator, speed: float, box: Box, radius: float,
              keep: KeepOut) -> ConstantVelocityMotion | None:
    """One draw of a crossing: constant velocity ``speed`` along a random line through a
    random point of ``box``, first seen up to ``CROSS_LEAD`` seconds before it reaches that
    point; ``None`` where the line comes within the keep-out."""
    y0, y1, z0, z1 = box
    heading = rng.uniform(0, 2 * math.pi)
    d = np.array([math.cos(heading), math.sin(heading)])
    through = np.array([rng.uniform(y0, y1), rng.uniform(z0, z1)])
    lead = rng.uniform(0.0, CROSS_LEAD)
    p0 = through - d * speed * lead
    motion = ConstantVelocityMotion(
        kind="constant_velocity", position=_pair(p0), velocity=_pair(speed * d)
    )
    # the line's closest approach to the start and the goal is what matters
    for p, m in keep:
        off = p - through
        if abs(off[0] * d[1] - off[1] * d[0]) < radius + m:
            return None
    return motion


def _dynamic_draw(
    scenario: Scenario, field: RandomField, rng: np.random.Generator, keep: KeepOut
) -> Draw:
    """One attempt at a moving obstacle (a sweep or a crossing) that never enters ``keep``."""

    def draw() -> ObstacleSpec | None:
        radius = float(rng.uniform(*field.radius))
        speed = float(rng.uniform(*field.speed))
        box = _arena_box(scenario, radius)
        y0, y1, z0, z1 = box
        if y1 <= y0 or z1 <= z0:
            return None
        # half sinusoidal sweeps, half crossings
        make = _sweep if rng.uniform() < 0.5 else _crossing
        motion = make(rng, speed, box, radius, keep)
        return None if motion is None else ObstacleSpec(radius=radius, motion=motion)

    return draw


def generate(scenario: Scenario) -> list[ObstacleSpec]:
    """The random obstacles of ``scenario.random_obstacles`` drawn with ``scenario.seed``."""
    field = scenario.random_obstacles
    if field is None:
        return []
    rng = np.random.default_rng(scenario.seed)
    make_draw = _dynamic_draw if field.kind == "dynamic" else _static_draw
    return _place(field, make_draw(scenario, field, rng, _keepout(scenario, field)))


def map_obstacles(spec: MapSpec) -> list[ObstacleSpec]:
    """The static discs of an occupancy map (see :class:`~.schema.MapSpec`)."""
    from pathlib import Path

    from quadcbf.world.occupancy import occupied_points
    from quadcbf.world.occupancy import read_grid

    path = Path(spec.image)
    if not path.is_absolute() and not path.exists():
        path = Path(__file__).parent / "builtin" / spec.image
    if not path.exists():
        raise QuadcbfError(f"map.image: '{spec.image}' not found")
    grid = read_grid(path, spec.threshold)
    points = occupied_points(grid, spec.resolution, spec.origin)
    radius = spec.resolution / math.sqrt(2.0)
    return [ObstacleSpec(radius=radius, position=_pair(p)) for p in points]


def resolve(scenario: Scenario) -> Scenario:
    """The scenario with its random field and its map expanded into explicit obstacles
    (``seed`` kept) and ``planner.kind: auto`` replaced by the kind it flies
    (:attr:`Scenario.planner_kind`), so that the resolved file alone reproduces the run."""
    if scenario.planner.kind == "auto":
        planner = scenario.planner.model_copy(update={"kind": scenario.planner_kind})
        scenario = scenario.model_copy(update={"planner": planner})
    if scenario.random_obstacles is None and scenario.map is None:
        return scenario
    extra = generate(scenario) + ([] if scenario.map is None else map_obstacles(scenario.map))
    data = scenario.model_dump()
    data["map"] = None
    data["obstacles"] = [o.model_dump() for o in scenario.obstacles] + [
        o.model_dump() for o in extra
    ]
    data["random_obstacles"] = None
    return Scenario.model_validate(data)
