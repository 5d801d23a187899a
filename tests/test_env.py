"""The Gymnasium environment: the checker, and the safety filter's effect on a seeded random
policy (the same seeds and actions with and without it)."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from quadcbf.envs import ENV_ID
from quadcbf.envs import QuadcbfEnv
from quadcbf.envs import SafetyFilterWrapper
from quadcbf.errors import QuadcbfError
from quadcbf.kernels.barriers import collision
from quadcbf.kernels.layout import Hit


def random_episode(
    env: QuadcbfEnv | SafetyFilterWrapper, seed: int, hold: int = 25
) -> tuple[dict, float]:
    """A seeded random policy (a new uniform action every ``hold`` steps) until the episode
    ends; returns the last info and the smallest clearance seen."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    action = env.action_space.sample()
    lowest = np.inf
    n = 0
    while True:
        if n % hold == 0:
            action = env.action_space.sample()
        _, _, terminated, truncated, info = env.step(action)
        lowest = min(lowest, info["clearance"])
        n += 1
        if terminated or truncated:
            return info, lowest


def test_check_env() -> None:
    with pytest.warns(UserWarning):  # the checker warns of the unbounded observation box
        check_env(QuadcbfEnv("dense6"), skip_render_check=True)


def test_filter_keeps_a_random_policy_safe() -> None:
    safe = QuadcbfEnv("dense12", filter=True, duration=4.0)
    unsafe = QuadcbfEnv("dense12", filter=False, duration=4.0)
    for seed in range(4):
        info, lowest = random_episode(safe, seed)
        assert info["outcome"] == "time_limit", (seed, info)
        assert lowest > 0.0
        # the env's collision verdict is the kernels' test, checked independently here
        table = safe.field.at(safe.t).table
        assert collision(safe.state, table, safe.radius, safe.arena_box)[0] == Hit.NONE.value
        info, lowest = random_episode(unsafe, seed)
        assert info["outcome"] == "collision", (seed, info)
        assert info["collided_with"]
        assert lowest < 0.0


def test_intervention_is_reported() -> None:
    env = QuadcbfEnv("dense12", duration=2.0)
    env.reset(seed=0)
    # full thrust down from 1 m above the ground: the filter must intervene
    _, _, _, _, info = env.step(np.array([0.0, -1.0], dtype=np.float32))
    assert info["intervened"] and info["correction"] > 0
    assert info["a_safe"][1] > info["a_nominal"][1]
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))  # hover: safe as it is
    assert not info["intervened"]


def test_make_random_field_and_vector_api() -> None:
    env = gymnasium.make(
        ENV_ID, scenario="tuned", random_obstacles={"kind": "dense", "count": 5}, duration=1.0
    )
    obs_a, _ = env.reset(seed=3)
    obs_b, _ = env.reset(seed=3)
    obs_c, _ = env.reset(seed=4)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert not np.array_equal(obs_a, obs_c)  # another seed, another field
    assert obs_a[8 + 6 :: 7].sum() == 5  # five obstacle rows are real
    vec = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", duration=1.0)
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (2, *env.observation_space.shape)
    obs, reward, *_ = vec.step(np.zeros((2, 2), dtype=np.float32))
    assert reward.shape == (2,)


def test_options_are_validated() -> None:
    with pytest.raises(QuadcbfError, match=r"^action_scale:"):
        QuadcbfEnv("dense6", action_scale=0.0)
    with pytest.raises(QuadcbfError, match=r"^frame_skip:"):
        QuadcbfEnv("dense6", frame_skip=0)
    env = QuadcbfEnv("dense6")
    env.reset(seed=0)
    with pytest.raises(QuadcbfError, match=r"^action:"):
        env.step(np.array([np.nan, 0.0]))


def test_wrapper_filters_any_agents_action() -> None:
    for seed in range(3):
        raw = QuadcbfEnv("dense12", filter=False, duration=4.0)
        info, _ = random_episode(raw, seed)
        assert info["outcome"] == "collision"
        wrapped = SafetyFilterWrapper(QuadcbfEnv("dense12", filter=False, duration=4.0))
        info, lowest = random_episode(wrapped, seed)
        assert info["outcome"] == "time_limit", (seed, info)
        assert lowest > 0.0
    with pytest.raises(QuadcbfError, match=r"^env:"):
        SafetyFilterWrapper(gymnasium.make("CartPole-v1"))
