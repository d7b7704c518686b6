"""The SB3 adapter over one native kernel: bit-identical to SB3's DummyVecEnv over the single
env, its VecEnv API, and PPO and SAC training on it."""

from __future__ import annotations

import threading
import warnings

import gymnasium as gym
import numpy as np
import pytest
from threads import hammer_two_threads

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

from auv_gym.wrappers.sb3 import TrackingSB3VecEnv, make_sb3_vec_env

SHORT = {"horizon_s": 0.6, "lost_track_m": 1.2}


def _same_infos(a: list[dict], b: list[dict], where: str) -> None:
    assert len(a) == len(b), where
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        assert list(x) == list(y), f"{where} env {i}: keys {list(x)} vs {list(y)}"
        for k in x:
            if k == "episode":
                # Monitor's statistics: return and length exactly, the wall-clock time as a float
                ex, ey = x[k], y[k]
                assert list(ex) == list(ey) == ["r", "l", "t"], where
                assert type(ex["r"]) is type(ey["r"]) and ex["r"] == ey["r"], f"{where} env {i} return"
                assert type(ex["l"]) is type(ey["l"]) and ex["l"] == ey["l"], f"{where} env {i} length"
                assert isinstance(ex["t"], float) and ex["t"] >= 0.0, where
            elif isinstance(x[k], np.ndarray):
                assert x[k].dtype == y[k].dtype and x[k].tobytes() == y[k].tobytes(), f"{where} env {i} {k}"
            else:
                assert type(x[k]) is type(y[k]) and x[k] == y[k], f"{where} env {i} {k}: {x[k]!r} vs {y[k]!r}"


@pytest.mark.parametrize("env_id", ["auv_gym/Tracking-v0", "auv_gym/RandomTracking-v0"])
def test_bit_identical_to_dummy_vec_env(env_id: str) -> None:
    n = 4
    native = make_sb3_vec_env(env_id, num_envs=n, **SHORT)
    # over Monitor: the adapter reports episodes as Monitor does (info["episode"])
    dummy = DummyVecEnv([lambda: Monitor(gym.make(env_id, **SHORT)) for _ in range(n)])
    rng = np.random.default_rng(5)
    dones_seen = 0
    episodes = 0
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
            episodes += sum("episode" in d for d in i1)
    assert dones_seen > 10 and episodes == dones_seen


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
    # Monitor's statistics are in the infos: the adapter answers as DummyVecEnv over Monitor
    assert venv.env_is_wrapped(Monitor) == [True, True, True]
    assert venv.env_is_wrapped(gym.Wrapper, indices=[0]) == [True]
    assert venv.env_is_wrapped(gym.wrappers.TimeLimit) == [False, False, False]
    assert TrackingSB3VecEnv(2, monitor=False).env_is_wrapped(Monitor) == [False, False]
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

    venv = make_sb3_vec_env("auv_gym/Tracking-v0", num_envs=8, seed=0, horizon_s=0.6)
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    # the adapter reports episodes: SB3 fills the buffer behind rollout/ep_rew_mean
    assert model.ep_info_buffer is not None and len(model.ep_info_buffer) >= 8
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "not wrapped with a Monitor" warning
        mean, _ = evaluate_policy(model, venv, n_eval_episodes=4)
    lo, hi = venv.get_attr("reward_bounds")[0]
    assert np.isfinite(mean) and lo * 12 <= mean <= hi * 12


@pytest.mark.slow
def test_sac_trains_on_the_adapter() -> None:
    from stable_baselines3 import SAC

    venv = make_sb3_vec_env("auv_gym/RandomTracking-v0", num_envs=4, seed=1, horizon_s=3.0)
    model = SAC("MlpPolicy", venv, learning_starts=64, buffer_size=2000, batch_size=32, train_freq=1,
                gradient_steps=1, seed=0, device="cpu")
    model.learn(total_timesteps=400)
    assert model.num_timesteps >= 400 and model.replay_buffer.size() > 64
    obs = venv.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4, 2) and np.all(np.abs(action) <= 1.0)


def test_episode_statistics_match_a_hand_count_and_vec_monitor() -> None:
    venv = make_sb3_vec_env("auv_gym/Tracking-v0", num_envs=3, seed=2, **SHORT)
    plain = VecMonitor(make_sb3_vec_env("auv_gym/Tracking-v0", num_envs=3, seed=2, monitor=False, **SHORT))
    venv.reset()
    plain.reset()
    ret, length, seen = np.zeros(3), np.zeros(3, dtype=int), 0
    for _ in range(30):
        a = np.full((3, 2), 0.4, dtype=np.float32)
        _, rew, done, infos = venv.step(a)
        _, rew2, _, infos2 = plain.step(a)
        ret += venv._rew  # the float64 rewards, summed as Monitor sums them
        length += 1
        for i in range(3):
            assert ("episode" in infos[i]) == bool(done[i]) == ("episode" in infos2[i])
            if done[i]:
                ep = infos[i]["episode"]
                assert ep["l"] == length[i] == infos2[i]["episode"]["l"]
                assert ep["r"] == round(float(ret[i]), 6)
                assert ep["r"] == pytest.approx(float(infos2[i]["episode"]["r"]), abs=1e-4)
                ret[i], length[i], seen = 0.0, 0, seen + 1
    assert seen >= 6


def test_vec_monitor_over_the_monitoring_adapter_warns() -> None:
    with pytest.warns(UserWarning, match="Monitor"):
        VecMonitor(make_sb3_vec_env("auv_gym/Tracking-v0", num_envs=2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        VecMonitor(make_sb3_vec_env("auv_gym/Tracking-v0", num_envs=2, monitor=False))


def test_evaluate_policy_counts_whole_episodes_without_a_monitor_warning() -> None:
    from stable_baselines3.common.evaluation import evaluate_policy

    from auv_gym.controllers import NFTSM

    venv = make_sb3_vec_env("auv_gym/PaperLine-v0", num_envs=2, seed=0, horizon_s=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rewards, lengths = evaluate_policy(NFTSM(venv), venv, n_eval_episodes=4, return_episode_rewards=True)
    assert lengths == [20, 20, 20, 20] and len(rewards) == 4


def test_step_before_reset_and_after_close_raise() -> None:
    venv = TrackingSB3VecEnv(2)
    with pytest.raises(gym.error.ResetNeeded, match="before reset"):
        venv.step(np.zeros((2, 2), dtype=np.float32))
    venv.reset()
    venv.step(np.zeros((2, 2), dtype=np.float32))
    venv.close()
    venv.close()  # twice is fine
    with pytest.raises(gym.error.ClosedEnvironmentError):
        venv.step(np.zeros((2, 2), dtype=np.float32))
    with pytest.raises(gym.error.ClosedEnvironmentError):
        venv.reset()


def test_dummy_vec_env_also_raises_before_reset() -> None:
    # what the adapter matches: DummyVecEnv over Monitor(gym.make(...)) refuses too
    dummy = DummyVecEnv([lambda: Monitor(gym.make("auv_gym/Tracking-v0"))])
    with pytest.raises((RuntimeError, gym.error.ResetNeeded)):
        dummy.step(np.zeros((1, 2), dtype=np.float32))


def test_another_threads_step_async_is_refused_not_mixed() -> None:
    venv = TrackingSB3VecEnv(2)
    venv.reset()
    venv.step_async(np.full((2, 2), 0.5, dtype=np.float32))
    errors: list[BaseException] = []

    def other() -> None:
        for call in (lambda: venv.step_async(np.full((2, 2), -0.5, dtype=np.float32)), venv.step_wait, venv.reset):
            try:
                call()
            except RuntimeError as e:
                errors.append(e)

    t = threading.Thread(target=other)
    t.start()
    t.join()
    assert len(errors) == 3 and all("two threads at once" in str(e) for e in errors)
    obs, *_ = venv.step_wait()  # this thread's actions, untouched
    assert np.all(obs[:, 15:17] == 0.5)


def test_two_threads_hammering_step_get_a_clear_error_and_never_mixed_actions() -> None:
    venv = TrackingSB3VecEnv(64, horizon_s=1000.0, lost_track_m=1000.0)
    venv.reset()
    hammer_two_threads(venv.step, 64)
