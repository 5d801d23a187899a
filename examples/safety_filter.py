"""The safety filter on a hand-written policy: a PD law that flies straight at the goal,
through the obstacles in its way. The filter returns the nearest safe acceleration at each
position period; the attitude layer turns it into rotor inputs.

    python examples/safety_filter.py [--duration 12]
"""

from __future__ import annotations

import argparse

import numpy as np

from quadcbf import SafetyFilter
from quadcbf.kernels.layout import State
from quadcbf.model.plant import PlanarQuadrotor
from quadcbf.settings import Rates, VehicleParams
from quadcbf.world import Arena, Obstacle, ObstacleField, Static
from quadcbf.world.obstacles import Disc

GOAL = np.array([9.0, 9.0])


def policy(x: np.ndarray) -> np.ndarray:
    """A PD law to the goal, blind to the obstacles (m/s²)."""
    p = np.array([x[State.Y], x[State.Z]])
    v = np.array([x[State.VY], x[State.VZ]])
    a = 1.5 * (GOAL - p) - 2.0 * v
    return np.clip(a, -3.0, 3.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=12.0, help="seconds of flight")
    args = parser.parse_args()
    field = ObstacleField([
        Obstacle(Disc(0.8), Static(np.array([5.0, 5.0])), "centre"),
        Obstacle(Disc(0.6), Static(np.array([7.2, 7.0])), "late"),
    ])
    vehicle, rates, arena = VehicleParams(), Rates(), Arena()
    plant = PlanarQuadrotor(vehicle)
    safety = SafetyFilter(vehicle=vehicle, arena=arena, rates=rates)
    x = np.array([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    dt = 1.0 / rates.attitude
    every = rates.attitude_ticks_per_position
    interventions = steps = 0
    closest = np.inf
    for k in range(round(args.duration * rates.attitude)):
        t = k * dt
        snap = field.at(t)
        if k % every == 0:  # position period: filter the policy's command
            result = safety.filter(t, x, snap, policy(x), physical=True)
            interventions += result.intervened
            steps += 1
            assert result.u is not None
            u = result.u
        else:  # in between, the attitude layer tracks the held safe acceleration
            u = safety.controller.step(t, x, snap, part="attitude").u
        u, _ = plant.saturate(u)
        x = plant.step(x, u, dt)
        p = np.array([x[State.Y], x[State.Z]])
        gaps = np.linalg.norm(snap.position - p, axis=1) - snap.radius - vehicle.collision_radius
        closest = min(closest, float(gaps.min()))
    p = np.array([x[State.Y], x[State.Z]])
    print(f"filter intervened at {interventions} of {steps} position periods")
    print(f"smallest gap to an obstacle: {closest:.3f} m (never negative: no contact)")
    print(f"final distance to the goal: {np.linalg.norm(GOAL - p):.2f} m")
    assert closest > 0.0


if __name__ == "__main__":
    main()
