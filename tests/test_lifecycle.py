"""Lifecycle and misuse: stepping a finished episode, before the first reset or after close;
two threads on one env; arrays handed out under ``copy=True``; the registered time limit and
``max_episode_steps``."""

from __future__ import annotations

import pickle
import threading
import weakref
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from threads import hammer_two_threads

import auv_gym
from auv_gym.envs.vector import TrackingVectorEnv

ZERO = np.zeros(2, dtype=np.float32)


# --- the single env: a finished episode, before reset, after close ------------------------------


class _Sub(auv_gym.TrackingEnv):
    """A subclass with its own ``step`` (no bound fast path)."""

    def step(self, action: Any) -> Any:
        return super().step(action)


def test_stepping_after_truncation_raises_reset_needed() -> None:
    env = auv_gym.TrackingEnv(horizon_s=0.2)
    env.reset(seed=0)
    ts = []
    for _ in range(4):
        _, _, term, trunc, info = env.step(ZERO)
        ts.append(info["t"])
    assert trunc and not term and ts[-1] == pytest.approx(0.2)
    for _ in range(2):  # and it stays refused, the step does not run
        with pytest.raises(gym.error.ResetNeeded, match="episode ended"):
            env.step(ZERO)
    assert env.elapsed_steps == 4
    env.reset()
    assert env.step(ZERO)[4]["t"] == pytest.approx(0.05)


def test_stepping_after_a_lost_track_raises_and_no_reward_comes() -> None:
    env = auv_gym.TrackingEnv(trajectory="paper_line", init="paper", lost_track_m=1.0)
    env.reset(seed=0)
    for _ in range(400):
        _, _, term, trunc, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        if term or trunc:
            break
    assert term and info["lost_track"]
    with pytest.raises(gym.error.ResetNeeded):
        env.step(ZERO)


def test_the_finished_episode_check_holds_on_every_path() -> None:
    """The bound fast path (no render mode), the Python step (a render mode), a subclass,
    wrappers from gym.make, and a pickled copy of a finished env."""
    envs = [
        auv_gym.TrackingEnv(horizon_s=0.1),
        auv_gym.TrackingEnv(horizon_s=0.1, render_mode="rgb_array"),
        _Sub(horizon_s=0.1),
        gym.make("auv_gym/Tracking-v1", horizon_s=0.1).unwrapped,
    ]
    assert envs[0].step.__self__ is envs[0]._kernel  # the bound fast path
    for env in envs:
        with pytest.raises(gym.error.ResetNeeded, match=r"before calling env\.reset"):
            env.step(ZERO)
        env.reset(seed=1)
        env.step(ZERO)
        assert env.step(ZERO)[3]
        with pytest.raises(gym.error.ResetNeeded, match="episode ended"):
            env.step(ZERO)
        copy = pickle.loads(pickle.dumps(env))
        with pytest.raises(gym.error.ResetNeeded, match="episode ended"):
            copy.step(ZERO)
    mid = auv_gym.TrackingEnv(horizon_s=1.0)
    mid.reset(seed=2)
    mid.step(ZERO)
    copy = pickle.loads(pickle.dumps(mid))
    assert copy.step(ZERO)[0].tobytes() == mid.step(ZERO)[0].tobytes()  # mid-episode: steps on
    assert pickle.loads(pickle.dumps(auv_gym.TrackingEnv()))._kernel.episode_ended is None


def test_a_wrapped_env_after_termination_raises_too() -> None:
    env = gym.make("auv_gym/PaperLine-v0", lost_track_m=1.0)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.array([1.0, 0.0], dtype=np.float32))
        done = term or trunc
    with pytest.raises(gym.error.ResetNeeded):
        env.step(ZERO)


@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_after_close_step_and_reset_raise(render_mode: str | None) -> None:
    env = auv_gym.TrackingEnv(render_mode=render_mode)
    env.reset(seed=0)
    env.step(ZERO)
    env.close()
    env.close()  # twice is allowed (Gymnasium's check_env asks for it)
    with pytest.raises(gym.error.ClosedEnvironmentError):
        env.step(ZERO)
    with pytest.raises(gym.error.ClosedEnvironmentError):
        env.reset()
    with pytest.raises(gym.error.ClosedEnvironmentError):
        pickle.loads(pickle.dumps(env)).step(ZERO)


# --- the native vector env ---------------------------------------------------------------------


def test_vector_env_before_reset_matches_sync_vector_env() -> None:
    native = TrackingVectorEnv(3)
    sync = gym.make_vec("auv_gym/Tracking-v0", num_envs=3, vectorization_mode="sync")
    a = np.zeros((3, 2), dtype=np.float32)
    with pytest.raises(gym.error.ResetNeeded):
        sync.step(a)  # SyncVectorEnv: its sub-envs' OrderEnforcing refuses
    with pytest.raises(gym.error.ResetNeeded, match="before reset"):
        native.step(a)
    # a masked reset of some sub-envs is not enough
    native.reset(options={"reset_mask": np.array([True, False, True])})
    with pytest.raises(gym.error.ResetNeeded, match=r"\[1\]"):
        native.step(a)
    native.reset(seed=0)
    native.step(a)


def test_vector_env_disabled_autoreset_refuses_an_ended_sub_env() -> None:
    v = TrackingVectorEnv(3, autoreset_mode=AutoresetMode.DISABLED, horizon_s=0.1)
    v.reset(seed=0)
    a = np.zeros((3, 2), dtype=np.float32)
    v.step(a)
    assert v.step(a)[3].all()
    with pytest.raises(gym.error.ResetNeeded, match="reset_mask"):
        v.step(a)
    v.reset(options={"reset_mask": np.array([True, True, False])})
    with pytest.raises(gym.error.ResetNeeded, match=r"\[2\]"):
        v.step(a)
    v.reset(options={"reset_mask": np.array([False, False, True])})
    assert not v.step(a)[3].any()


def test_vector_env_after_close_raises() -> None:
    v = gym.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode="vector_entry_point")
    v.reset(seed=0)
    v.close()
    v.close()
    with pytest.raises(gym.error.ClosedEnvironmentError):
        v.step(np.zeros((2, 2), dtype=np.float32))
    with pytest.raises(gym.error.ClosedEnvironmentError):
        v.reset()


# --- two threads on one env --------------------------------------------------------------------


class _ActionThatStepsFromAnotherThread:
    """An action whose conversion (``np.asarray``) makes another thread call ``call``
    while the owning call is under way; records what that thread got."""

    def __init__(self, call: Callable[[], Any], shape: tuple[int, ...]) -> None:
        self.call = call
        self.shape = shape
        self.raised: list[BaseException] = []

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        def other() -> None:
            try:
                self.call()
            except BaseException as e:
                self.raised.append(e)

        t = threading.Thread(target=other)
        t.start()
        t.join()
        return np.full(self.shape, 0.5)


def test_single_env_used_from_two_threads_at_once_raises_a_clear_error() -> None:
    env = auv_gym.TrackingEnv()
    env.reset(seed=0)
    action = _ActionThatStepsFromAnotherThread(lambda: env.step(np.array([-0.5, -0.5])), (2,))
    obs, *_ = env.step(action)
    assert len(action.raised) == 1 and isinstance(action.raised[0], RuntimeError)
    assert "TrackingEnv is being used from two threads at once" in str(action.raised[0])
    assert np.all(obs[15:17] == 0.5)  # this call's action, not the other thread's
    assert env.elapsed_steps == 1


def test_vector_env_used_from_two_threads_at_once_raises_a_clear_error() -> None:
    v = TrackingVectorEnv(3)
    v.reset(seed=0)
    action = _ActionThatStepsFromAnotherThread(lambda: v.step(np.full((3, 2), -0.5)), (3, 2))
    obs, *_ = v.step(action)
    assert len(action.raised) == 1 and isinstance(action.raised[0], RuntimeError)
    assert "TrackingVectorEnv is being used from two threads at once" in str(action.raised[0])
    assert np.all(obs[:, 15:17] == 0.5)
    assert v.get_attr("elapsed_steps") == (1, 1, 1)


@pytest.mark.parametrize("n", [64, 4096])
def test_two_threads_hammering_the_vector_env_never_mix_actions(n: int) -> None:
    v = TrackingVectorEnv(n, horizon_s=1000.0, lost_track_m=1000.0)
    v.reset(seed=0)
    hammer_two_threads(v.step, n)


# --- copy=True: an array handed out is never written again -------------------------------------


def test_copy_true_arrays_behind_a_weakref_are_never_written_again() -> None:
    v = TrackingVectorEnv(4, trajectory="random")
    v.reset(seed=0)
    rng = np.random.default_rng(0)
    out = v.step(rng.uniform(-1, 1, (4, 2)))
    arrays = [out[0], out[1], out[2], out[3], *(out[4][k] for k in ("tau_u", "x_e", "t", "lost_track"))]
    refs = [weakref.ref(a) for a in arrays]
    snaps = [a.copy() for a in arrays]
    del out, arrays
    for _ in range(6):
        v.step(rng.uniform(-1, 1, (4, 2)))
    for r, s in zip(refs, snaps, strict=True):
        a = r()
        if a is not None:  # alive (the kernel still holds it): untouched
            assert a.tobytes() == s.tobytes()


def test_copy_true_arrays_are_recycled_only_when_nobody_can_see_them() -> None:
    v = TrackingVectorEnv(4)
    v.reset(seed=0)
    a = np.zeros((4, 2))
    held = v.step(a)[0]
    snap = held.copy()
    seen = set()
    for _ in range(8):
        obs = v.step(a)[0]
        seen.add(obs.ctypes.data)
        assert obs.ctypes.data != held.ctypes.data
        del obs
    assert held.tobytes() == snap.tobytes()
    assert len(seen) <= 2  # dropped outputs are reused (no allocation per step)


# --- registration and max_episode_steps --------------------------------------------------------


@pytest.mark.parametrize("env_id", auv_gym.ENV_IDS)
def test_registration_sets_max_episode_steps_to_the_horizon(env_id: str) -> None:
    spec = gym.spec(env_id)
    cfg = auv_gym.build_config(**auv_gym.PRESETS[env_id])
    assert spec.max_episode_steps == round(cfg["horizon_s"] / cfg["dt_s"])
    env = gym.make(env_id)
    assert env.spec is not None and env.spec.max_episode_steps == env.unwrapped.max_episode_steps
    timed = gym.wrappers.TimeAwareObservation(gym.make(env_id))
    obs, _ = timed.reset(seed=0)
    assert obs.shape == (env.observation_space.shape[0] + 1,)


def _length(env: gym.Env, action: np.ndarray) -> tuple[int, bool]:
    env.reset(seed=0)
    k = 0
    while True:
        k += 1
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            return k, bool(trunc and not term)


@pytest.mark.parametrize("n", [7, 25, 45])
def test_make_max_episode_steps_sets_the_episode_length(n: int) -> None:
    # default horizon of 20 steps (dt 0.05, 1 s): shorter and longer limits are both honoured
    kw = {"horizon_s": 1.0, "lost_track_m": 50.0}
    env = gym.make("auv_gym/Tracking-v0", max_episode_steps=n, **kw)
    assert _length(env, ZERO) == (n, True)
    assert env.spec is not None and env.spec.max_episode_steps == n and env.unwrapped.max_episode_steps == n
    assert _length(env, ZERO) == (n, True)  # and again
    manual = gym.wrappers.TimeLimit(auv_gym.TrackingEnv(**kw), n)
    assert _length(manual, ZERO) == (n, True)
    native = gym.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode="vector_entry_point",
                          max_episode_steps=n, **kw)
    native.reset(seed=0)
    a = np.zeros((2, 2), dtype=np.float32)
    for k in range(n):
        trunc = native.step(a)[3]
        assert trunc.all() == (k == n - 1)


def test_a_longer_horizon_s_overrides_the_registered_time_limit() -> None:
    env = gym.make("auv_gym/Tracking-v0", horizon_s=40.0, lost_track_m=50.0)
    assert _length(env, ZERO) == (800, True)
    assert env.spec is not None and env.spec.max_episode_steps == 800
    shorter = gym.make("auv_gym/Tracking-v0", horizon_s=1.0)
    assert _length(shorter, ZERO) == (20, True)
    timed = gym.wrappers.TimeAwareObservation(gym.make("auv_gym/Tracking-v0", horizon_s=40.0))
    with pytest.raises(ValueError, match="max_episode_steps=800"):
        timed.reset(seed=0)
    ok = gym.wrappers.TimeAwareObservation(gym.make("auv_gym/Tracking-v0", horizon_s=40.0, max_episode_steps=800))
    ok.reset(seed=0)
    native = gym.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode="vector_entry_point", horizon_s=40.0)
    assert native.unwrapped.max_episode_steps == 800


def test_max_episode_steps_seeds_and_the_stream_are_unchanged() -> None:
    """Lengthening the horizon through max_episode_steps changes when the episode ends, nothing
    else: the same seed gives the same steps."""
    a = gym.make("auv_gym/RandomTracking-v0", max_episode_steps=700)
    b = gym.make("auv_gym/RandomTracking-v0")
    for env in (a, b):
        env.reset(seed=3)
    for _ in range(30):
        x, y = a.step(np.array([0.2, -0.1], dtype=np.float32)), b.step(np.array([0.2, -0.1], dtype=np.float32))
        assert x[0].tobytes() == y[0].tobytes() and x[1] == y[1]
    a.reset()
    b.reset()
    assert a.unwrapped.trajectory() == b.unwrapped.trajectory()
