"""The SB3 adapter over one native kernel: bit-identical to SB3's DummyVecEnv over the single
env, its VecEnv API, and PPO and SAC training on it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

from auv_gym.wrappers.sb3 import TrackingSB3VecEnv, make_sb3_vec_env

SHORT = {"horizon_s": 0.6, "lost_track_m": 1.2}


def _same_infos(a: list[dict], b: list[dict], where: str) -> None:
    assert len(a) == len(b), where
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        assert list(x) == list(y), f"{where} env {i}: keys {list(x)} vs {list(y)}"
        for k in x:
            if isinstance(x[k], np.ndarray):
                assert x[k].dtype == y[k].dtype and x[k].tobytes() == y[k].tobytes(), f"{where} env {i} {k}"
            else:
                assert type(x[k]) is type(y[k]) and x[k] == y[k], f"{where} env {i} {k}: {x[k]!r} vs {y[k]!r}"


@pytest.mark.parametrize("env_id", ["auv_gym/Tracking-v0", "auv_gym/RandomTracking-v0"])
def test_bit_identical_to_dummy_vec_env(env_id: str) -> None:
    n = 4
    native = make_sb3_vec_env(env_id, num_envs=n, **SHORT)
    dummy = DummyVecEnv([lambda: gym.make(env_id, **SHORT) for _ in range(n)])
    rng = np.random.default_rng(5)
    dones_seen = 0
    for phase, seed in enumerate([17, None]):
        if seed is not None:
            assert native.seed(seed) == dummy.seed(seed)
        o1, o2 = native.reset(), dummy.reset()
        assert o1.dtype == o2.dtype and o1.tobytes() == o2.tobytes(), f"reset {phase}"
        _same_infos(native.reset_infos, dummy.reset_infos, f"reset_infos {phase}")
        for k in range(40):
            a = rng.uniform(-1.2, 1.2, size=(n, 2)).astype(np.float32)
            (ob1, r1, d1, i1), (ob2, r2, d2, i2) = native.step(a), dummy.step(a)
            where = f"phase {phase} step {k}"
            assert ob1.tobytes() == ob2.tobytes() and r1.dtype == r2.dtype and r1.tobytes() == r2.tobytes(), where
            assert d1.dtype == d2.dtype and np.array_equal(d1, d2), where
            _same_infos(i1, i2, where)
            _same_infos(native.reset_infos, dummy.reset_infos, where + " reset_infos")
            dones_seen += int(d1.sum())
    assert dones_seen > 10


def test_vec_env_api() -> None:
    venv = TrackingSB3VecEnv(3, trajectory="random")
    assert venv.seed(5) == [5, 6, 7]
    venv.reset()
    venv.step(np.zeros((3, 2), dtype=np.float32))
    assert venv.get_attr("elapsed_steps") == [1, 1, 1]
    assert venv.get_attr("dt_s", indices=[0]) == [0.05]
    assert venv.get_attr("render_mode") == [None, None, None]
    refs = venv.env_method("reference", 2.0, indices=[1, 2])
    assert len(refs) == 2 and refs[0].shape == (8,) and not np.array_equal(refs[0], refs[1])
    assert len(venv.env_method("trajectory")) == 3
    venv.set_attr("tag", "x", indices=1)
    assert venv.get_attr("tag", indices=1) == ["x"]
    assert venv.env_is_wrapped(gym.Wrapper) == [False, False, False]
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.full((3, 2), np.inf))
    with pytest.raises(ValueError, match="unknown env id"):
        make_sb3_vec_env("auv_gym/Nope-v0")


def test_rendering_returns_tiled_frames() -> None:
    pytest.importorskip("PIL")
    venv = TrackingSB3VecEnv(2, render_mode="rgb_array")
    venv.reset()
    venv.step(np.zeros((2, 2), dtype=np.float32))
    img = venv.render()
    assert img is not None and img.ndim == 3 and img.shape[2] == 3


@pytest.mark.slow
def test_ppo_trains_on_the_adapter() -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy

    venv = VecMonitor(make_sb3_vec_env("auv_gym/Tracking-v0", num_envs=8, seed=0, horizon_s=3.0))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    mean, _ = evaluate_policy(model, venv, n_eval_episodes=4)
    lo, hi = venv.get_attr("reward_bounds")[0]
    assert np.isfinite(mean) and lo * 60 <= mean <= hi * 60


@pytest.mark.slow
def test_sac_trains_on_the_adapter() -> None:
    from stable_baselines3 import SAC

    venv = VecMonitor(make_sb3_vec_env("auv_gym/RandomTracking-v0", num_envs=4, seed=1, horizon_s=3.0))
    model = SAC("MlpPolicy", venv, learning_starts=64, buffer_size=2000, batch_size=32, train_freq=1,
                gradient_steps=1, seed=0, device="cpu")
    model.learn(total_timesteps=400)
    assert model.num_timesteps >= 400 and model.replay_buffer.size() > 64
    obs = venv.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4, 2) and np.all(np.abs(action) <= 1.0)
