"""Seeding as Gymnasium defines it; bit-identical rollouts; pickle and deepcopy."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import auv_gym


def _rollout(env: gym.Env, seed: int | None, steps: int = 300, action_seed: int = 0) -> list:
    out = []
    obs, info = env.reset(seed=seed)
    out.append((obs.tobytes(), tuple(sorted(info.items()))))
    rng = np.random.default_rng(action_seed)
    for _ in range(steps):
        obs, rew, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append((obs.tobytes(), float(rew).hex(), term, trunc, tuple(sorted(info.items()))))
        if term or trunc:
            obs, info = env.reset()
            out.append((obs.tobytes(), tuple(sorted(info.items()))))
    return out


@pytest.mark.parametrize("env_id", auv_gym.ENV_IDS)
def test_same_seed_gives_bit_identical_rollouts(env_id: str) -> None:
    a = _rollout(gym.make(env_id, horizon_s=2.0), seed=123)
    b = _rollout(gym.make(env_id, horizon_s=2.0), seed=123)
    assert a == b


def test_different_seeds_differ_for_random_tasks() -> None:
    a = _rollout(gym.make("auv_gym/RandomTracking-v0"), seed=1, steps=5)
    b = _rollout(gym.make("auv_gym/RandomTracking-v0"), seed=2, steps=5)
    assert a[0] != b[0]


def test_unseeded_reset_continues_the_stream() -> None:
    env = gym.make("auv_gym/RandomTracking-v0")
    first, _ = env.reset(seed=7)
    second, _ = env.reset()
    again, _ = env.reset(seed=7)
    assert not np.array_equal(first, second)
    np.testing.assert_array_equal(first, again)
    # the reference trajectory is redrawn per episode, from the kernel stream seeded by np_random
    env.reset(seed=7)
    t1 = env.unwrapped.trajectory()
    env.reset()
    assert env.unwrapped.trajectory() != t1


def test_kernel_seed_is_drawn_from_np_random() -> None:
    env = auv_gym.TrackingEnv(trajectory="random", disturbance="random")
    env.reset(seed=5)
    # re-seeding np_random the same way reproduces the episode
    env2 = auv_gym.TrackingEnv(trajectory="random", disturbance="random")
    env2.reset(seed=5)
    assert env.trajectory() == env2.trajectory()
    assert env.disturbance() == env2.disturbance()


@pytest.mark.parametrize("clone", [pickle.loads, copy.deepcopy], ids=["pickle", "deepcopy"])
def test_pickle_and_deepcopy_reproduce_the_next_step(clone) -> None:
    env = gym.make("auv_gym/RandomTracking-v0")
    env.reset(seed=11)
    rng = np.random.default_rng(3)
    for _ in range(17):
        env.step(rng.uniform(-1, 1, 2).astype(np.float32))
    raw = env.unwrapped
    other = clone(pickle.dumps(raw)) if clone is pickle.loads else clone(raw)
    for _ in range(50):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        o1, r1, te1, tr1, i1 = raw.step(a)
        o2, r2, te2, tr2, i2 = other.step(a)
        assert o1.tobytes() == o2.tobytes() and r1 == r2 and te1 == te2 and tr1 == tr2 and i1 == i2
    # the random streams were copied too: the next unseeded episode is the same
    o1, _ = raw.reset()
    o2, _ = other.reset()
    assert o1.tobytes() == o2.tobytes()


def test_pinned_initial_state() -> None:
    env = auv_gym.TrackingEnv(trajectory="paper_line", init="paper")
    state = [0.5, 0.25, 0.1, 0.3, 0.0, 0.0]
    env.reset(seed=0, options={"state": state})
    np.testing.assert_array_equal(env.state, state)


def test_instance_bound_step_is_the_class_step() -> None:
    """Without a render mode ``env.step`` is the kernel's method bound on the instance (no
    Python frame per step); it must behave exactly as ``TrackingEnv.step``, for arrays and for
    the other action types, and a subclass that overrides ``step`` keeps its override."""
    fast, slow = auv_gym.TrackingEnv(trajectory="random"), auv_gym.TrackingEnv(trajectory="random")
    assert "step" in vars(fast)
    fast.reset(seed=4)
    slow.reset(seed=4)
    rng = np.random.default_rng(0)
    for k in range(120):
        a = rng.uniform(-1, 1, 2)
        action = [a[0], a[1]] if k % 3 == 0 else a.astype(np.float32) if k % 3 == 1 else a
        o1, r1, te1, tr1, i1 = fast.step(action)
        o2, r2, te2, tr2, i2 = auv_gym.TrackingEnv.step(slow, action)
        assert o1.tobytes() == o2.tobytes() and r1 == r2 and (te1, tr1) == (te2, tr2) and i1 == i2
    with pytest.raises(TypeError, match="real numbers"):
        fast.step(["a", "b"])
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        fast.step(np.zeros(3))

    class Counting(auv_gym.TrackingEnv):
        calls = 0

        def step(self, action):  # type: ignore[override]
            Counting.calls += 1
            return super().step(action)

    c = Counting()
    c.reset(seed=0)
    c.step(np.zeros(2, np.float32))
    assert "step" not in vars(c) and Counting.calls == 1
    assert "step" not in vars(auv_gym.TrackingEnv(render_mode="rgb_array"))
