"""The -v1 ids: the extended observation and the body heading term, on top of the -v0 tasks."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import auv_gym
from auv_gym.config import TASK_VERSIONS, build_config


@pytest.mark.parametrize("env_id", [i for i in auv_gym.ENV_IDS if i.endswith("-v1")])
def test_v1_ids_are_the_v0_tasks_at_task_version_1(env_id: str) -> None:
    v0 = gym.make(env_id.replace("-v1", "-v0")).unwrapped
    v1 = gym.make(env_id).unwrapped
    assert v1.observation_space.shape == (27,) and v0.observation_space.shape == (17,)
    assert v1.config["reward"]["heading"] == "body" and v0.config["reward"]["heading"] == "course"
    assert {**v1.config, "observation": "base", "reward": v0.config["reward"]} == v0.config
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(v1)
    # same seed, same actions: the same dynamics; the first 17 components are the v0 observation
    a, _ = v0.reset(seed=3)
    b, _ = v1.reset(seed=3)
    assert np.array_equal(a, b[:17])
    for _ in range(30):
        act = np.array([0.4, -0.3], np.float32)
        a, *_ = v0.step(act)
        b, *_ = v1.step(act)
        assert np.array_equal(a, b[:17])
        assert np.all(np.abs(b) <= v1.observation_space.high)


def test_ext_names_and_values() -> None:
    env = gym.make("auv_gym/Tracking-v1")
    obs, _ = env.reset(seed=0)
    names = auv_gym.OBS_NAMES + auv_gym.EXT_NAMES
    o = dict(zip(names, obs.astype(np.float64), strict=True))
    # body-frame reference velocity: the inertial one rotated by -psi
    c, s = o["cos_psi"], o["sin_psi"]
    assert o["xd_dot_body_m_s"] == pytest.approx(c * o["xd_dot_m_s"] + s * o["yd_dot_m_s"], abs=1e-6)
    speed = np.hypot(o["xd_dot_m_s"], o["yd_dot_m_s"])
    assert o["cos_course_err"] == pytest.approx(o["xd_dot_body_m_s"] / speed, abs=1e-6)
    along = (o["xd_dot_m_s"] * o["x_e_m"] + o["yd_dot_m_s"] * o["y_e_m"]) / speed
    assert o["e_along_m"] == pytest.approx(along, abs=1e-6)


def test_user_reward_weights_keep_the_version_changes() -> None:
    env = gym.make("auv_gym/RandomTracking-v1", reward={"w_track": 2.0})
    assert env.unwrapped.config["reward"]["heading"] == "body"
    assert env.unwrapped.config["reward"]["w_track"] == 2.0
    assert env.observation_space.shape == (27,)
    assert gym.make("auv_gym/RandomTracking-v1", observation="base").observation_space.shape == (17,)


def test_the_body_heading_term_penalises_spinning() -> None:
    # hold a full left yaw moment with thrust: the hull spins while the course still follows
    # the reference roughly; the v1 heading term pays about half on average, the v0 term more
    def heading_reward(env_id: str) -> float:
        # lost_track_m 20: the spin drifts 5 m off the reference at step 195, and a finished
        # episode cannot be stepped on
        env = gym.make(env_id, reward={"w_track": 0.0, "w_effort": 0.0, "w_smooth": 0.0}, lost_track_m=20.0)
        env.reset(seed=1)
        total = 0.0
        for _ in range(200):
            _, r, *_ = env.step(np.array([0.5, 1.0], np.float32))
            total += float(r)
        return total / 200 / 0.2

    assert heading_reward("auv_gym/Tracking-v1") < 0.6


@pytest.mark.parametrize(("value", "exc"), [(2, ValueError), ("1", TypeError), (True, TypeError)])
def test_invalid_task_version(value: object, exc: type) -> None:
    with pytest.raises(exc, match="task_version"):
        build_config(task_version=value)
    assert sorted(TASK_VERSIONS) == [0, 1]


def test_invalid_observation_and_heading_are_rejected() -> None:
    with pytest.raises(ValueError, match="observation"):
        build_config(observation="wide")
    with pytest.raises(TypeError, match="observation must be a string"):
        build_config(observation=1)
    with pytest.raises(ValueError, match="heading"):
        build_config(reward={"heading": "stern"})
