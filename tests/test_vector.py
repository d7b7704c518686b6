"""The native vector env against Gymnasium's SyncVectorEnv over the single env."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import auv_gym
from auv_gym.envs.vector import TrackingVectorEnv


def _same(a, b, what: str) -> None:
    assert type(a) is type(b), (what, type(a), type(b))
    if isinstance(a, tuple | list):
        assert len(a) == len(b), what
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{what}[{k}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), (what, a.keys() ^ b.keys())
        for k in a:
            _same(a[k], b[k], f"{what}.{k}")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, (what, a.dtype, b.dtype, a.shape, b.shape)
        if a.dtype == object:
            for x, y in zip(a, b, strict=True):
                if x is None or y is None:
                    assert x is y, what
                else:
                    _same(x, y, what)
        else:
            assert a.tobytes() == b.tobytes(), what
    else:
        assert a == b, what


@pytest.mark.parametrize("env_id", auv_gym.ENV_IDS)
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_bit_identical_to_sync_vector_env_across_autoresets(env_id: str, mode: AutoresetMode) -> None:
    n, horizon = 5, 1.5  # 30 steps per episode: several autoresets in 200 steps
    native = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", horizon_s=horizon,
                          autoreset_mode=mode)
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", horizon_s=horizon,
                        vector_kwargs={"autoreset_mode": mode})
    assert isinstance(native.unwrapped, TrackingVectorEnv)
    _same(native.reset(seed=42), sync.reset(seed=42), "reset")
    rng = np.random.default_rng(1)
    ended = 0
    for k in range(200):
        # occasional huge actions make some episodes end early (lost track) at different times
        a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        r1, r2 = native.step(a), sync.step(a)
        _same(r1, r2, f"step {k}")
        ended += int(np.sum(r1[2] | r1[3]))
    assert ended >= 2 * n
    # a second seeded reset, then unseeded resets continue each stream
    _same(native.reset(seed=[7, None, 9, None, 11]), sync.reset(seed=[7, None, 9, None, 11]), "reseed")
    _same(native.reset(), sync.reset(), "unseeded")


def test_make_vec_spaces_and_metadata() -> None:
    env = gym.make_vec("auv_gym/RandomTracking-v0", num_envs=8, vectorization_mode="vector_entry_point")
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.observation_space.shape == (8, 17) and env.action_space.shape == (8, 2)
    assert env.single_observation_space == auv_gym.TrackingEnv(**auv_gym.PRESETS["auv_gym/RandomTracking-v0"]
                                                               ).observation_space
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert set(info) >= {"tau_u", "_tau_u", "pos_error", "diverged", "lost_track"}
    assert info["_pos_error"].all() and info["diverged"].dtype == np.bool_


def test_default_vectorization_is_the_native_env() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make_vec("auv_gym/Tracking-v0", num_envs=3)
    assert isinstance(env.unwrapped, TrackingVectorEnv)


def test_sub_envs_have_independent_streams() -> None:
    env = TrackingVectorEnv(4, trajectory="random", disturbance="random")
    env.reset(seed=0)
    trajs = env.call("trajectory")
    assert len({str(t) for t in trajs}) == 4


def test_copy_flag() -> None:
    env = TrackingVectorEnv(2, copy=False)
    o1, _ = env.reset(seed=0)
    o2, *_ = env.step(np.zeros((2, 2), np.float32))
    assert o1 is o2
    env = TrackingVectorEnv(2)
    o1, _ = env.reset(seed=0)
    o2, *_ = env.step(np.zeros((2, 2), np.float32))
    assert o1 is not o2


@pytest.mark.parametrize(("actions", "exc"), [(np.zeros((3, 2)), ValueError), (np.zeros(4), ValueError),
                                               (np.array([["a", "b"], ["c", "d"]]), TypeError)])
def test_bad_actions(actions, exc) -> None:
    env = TrackingVectorEnv(2)
    env.reset(seed=0)
    with pytest.raises(exc):
        env.step(actions)


def test_nan_action_raises_value_error() -> None:
    env = TrackingVectorEnv(2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([[0.0, 0.0], [np.nan, 0.0]], dtype=np.float32))


def test_invalid_arguments() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        TrackingVectorEnv(0)
    with pytest.raises(ValueError, match="dt_s"):
        TrackingVectorEnv(2, dt_s=-1.0)
    with pytest.raises(ValueError):
        TrackingVectorEnv(2, autoreset_mode="sometimes")
