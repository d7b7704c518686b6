"""The SB3 VecEnv adapter over the native batch."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

import auv_gym
from auv_gym.wrappers.sb3 import TrackingSB3VecEnv, make_sb3_vec_env


def test_matches_a_dummy_vec_env_of_single_envs_across_autoresets() -> None:
    kw = {**auv_gym.PRESETS["auv_gym/RandomTracking-v0"], "horizon_s": 1.0}
    native = TrackingSB3VecEnv(3, **kw)
    dummy = DummyVecEnv([lambda: auv_gym.TrackingEnv(**kw) for _ in range(3)])
    native.seed(5)
    dummy.seed(5)
    np.testing.assert_array_equal(native.reset(), dummy.reset())
    rng = np.random.default_rng(0)
    dones = 0
    for _ in range(70):
        a = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        o1, r1, d1, i1 = native.step(a)
        o2, r2, d2, i2 = dummy.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for x, y in zip(i1, i2, strict=True):
            assert x.keys() == y.keys()
            for k in x:
                if k == "terminal_observation":
                    np.testing.assert_array_equal(x[k], y[k])
                else:
                    assert x[k] == y[k], k
        dones += int(d1.sum())
    assert dones >= 6  # 20-step episodes: three autoresets per env


def test_seed_get_attr_env_method() -> None:
    venv = make_sb3_vec_env("auv_gym/PaperLine-v0", num_envs=2, seed=3)
    venv.reset()
    assert venv.get_attr("dt_s") == [0.05, 0.05]
    assert venv.get_attr("max_episode_steps", indices=[1]) == [400]
    assert len(venv.env_method("state")) == 2
    np.testing.assert_array_equal(venv.env_method("state", indices=0)[0], np.zeros(6))
    assert venv.env_method("elapsed_steps") == [0, 0]
    assert venv.env_is_wrapped(object) == [False, False]  # type: ignore[arg-type]
    with pytest.raises(AttributeError):
        venv.get_attr("nonexistent")
    with pytest.raises(AttributeError):
        venv.set_attr("dt_s", 0.1)
    with pytest.raises(ValueError, match="unknown id"):
        make_sb3_vec_env("CartPole-v1")


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["PPO", "SAC"])
def test_sb3_trains_on_the_adapter(algo: str) -> None:
    import stable_baselines3
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    venv = VecNormalize(VecMonitor(make_sb3_vec_env("auv_gym/RandomTracking-v0", num_envs=4, seed=0, horizon_s=5.0)))
    cls = getattr(stable_baselines3, algo)
    kwargs = {"n_steps": 64, "batch_size": 64} if algo == "PPO" else {"learning_starts": 100, "batch_size": 64}
    model = cls("MlpPolicy", venv, seed=0, device="cpu", **kwargs)
    model.learn(1024)
    assert model.num_timesteps >= 1024
    assert len(model.ep_info_buffer) > 0  # episodes completed through the adapter's autoreset
    obs = venv.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4, 2)
