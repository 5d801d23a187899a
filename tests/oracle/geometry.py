"""Brute-force true geometry: the gap between the vehicle's disc and each obstacle's shape,
from the scenario's own motion models and a dense sampling of every ellipse's boundary
(independent of the kernels' foot-point solver)."""

from __future__ import annotations

import numpy as np

from quadcbf.results.log import RunLog
from quadcbf.scenarios import Scenario
from quadcbf.scenarios.builder import make_obstacles
from quadcbf.world.obstacles import Ellipse

#: Boundary samples of an ellipse; the sampled distance overestimates the true one by at
#: most the chord sagitta, below ``CHORD_ERROR`` for the semi-axes used in the tests (< 2 m).
SAMPLES = 2000
CHORD_ERROR = 3e-6


def boundary(shape: Ellipse, samples: int = SAMPLES) -> np.ndarray:
    """``samples`` points of the ellipse's boundary around its centre (world frame)."""
    a, b = shape.semi_axes
    s = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
    c, sn = np.cos(shape.angle), np.sin(shape.angle)
    u, v = a * np.cos(s), b * np.sin(s)
    return np.column_stack([c * u - sn * v, sn * u + c * v])


def min_gap(scenario: Scenario, log: RunLog) -> float:
    """The smallest gap over the flight between the vehicle's disc and any obstacle (m)."""
    field = make_obstacles(scenario)
    p = np.column_stack([log["y"], log["z"]])
    r_v = scenario.vehicle.collision_radius
    centres = np.array([field.at(float(t)).position for t in log["t"]])  # T × N × 2
    gaps = [np.inf]
    for j, ob in enumerate(field.obstacles):
        shape = ob.geometry
        if isinstance(shape, Ellipse):
            points = boundary(shape)
            for k0 in range(0, len(p), 1000):
                rel = p[k0 : k0 + 1000, None, :] - centres[k0 : k0 + 1000, j, None, :] - points
                gaps.append(float(np.min(np.linalg.norm(rel, axis=2))) - r_v)
        else:
            dist = np.linalg.norm(centres[:, j, :] - p, axis=1)
            gaps.append(float(np.min(dist - shape.radius - r_v)))
    return float(np.min(gaps))
