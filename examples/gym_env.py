"""The Gymnasium environment with and without the safety filter: the same seeded random
policy on the same static field.

    python examples/gym_env.py [--episodes 3] [--duration 10]
"""

from __future__ import annotations

import argparse

import gymnasium

import quadcbf.envs  # noqa: F401  (registers quadcbf/PlanarQuadObstacles-v0)


def episode(env: gymnasium.Env, seed: int) -> tuple[str, float, int]:
    env.reset(seed=seed)
    env.action_space.seed(seed)
    action = env.action_space.sample()
    interventions, n = 0, 0
    while True:
        if n % 25 == 0:  # a new random action every 25 steps (0.25 s)
            action = env.action_space.sample()
        _, _, terminated, truncated, info = env.step(action)
        interventions += info["intervened"]
        n += 1
        if terminated or truncated:
            return info["outcome"], info["t"], interventions


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--duration", type=float, default=10.0)
    args = parser.parse_args()
    for filt in (True, False):
        env = gymnasium.make(
            "quadcbf/PlanarQuadObstacles-v0", scenario="dense12", filter=filt,
            duration=args.duration,
        )
        for seed in range(args.episodes):
            outcome, t, k = episode(env, seed)
            print(f"filter={filt!s:<5} seed {seed}: {outcome:<12} at t = {t:5.2f} s, "
                  f"{k} interventions")


if __name__ == "__main__":
    main()
