"""Gymnasium's and SB3's environment checkers, for every registered id, with no warnings."""

from __future__ import annotations

import warnings

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import auv_gym


@pytest.mark.parametrize("env_id", auv_gym.ENV_IDS)
def test_gymnasium_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", auv_gym.ENV_IDS)
def test_sb3_check_env(env_id: str) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env.unwrapped, warn=True)
    env.close()


@pytest.mark.parametrize("env_id", auv_gym.ENV_IDS)
def test_observations_stay_in_space_over_long_random_rollouts(env_id: str) -> None:
    env = gym.make(env_id)
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    for _ in range(3000):
        obs, rew, term, trunc, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs), obs
        lo, hi = env.unwrapped.reward_bounds
        assert lo <= rew <= hi
        if term or trunc:
            obs, _ = env.reset()
            assert env.observation_space.contains(obs)
