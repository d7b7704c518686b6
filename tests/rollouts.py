"""Random-action rollouts of a registered id (shared by the task-version tests)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np


def rollout(env_id: str, steps: int = 150, seed: int = 3, **kwargs: object) -> tuple[np.ndarray, np.ndarray]:
    """The observations (every reset's included) and rewards of ``steps`` steps of
    ``gym.make(env_id, **kwargs)`` from ``reset(seed=seed)``, actions uniform in [-1, 1] from
    NumPy's generator seeded 0, resetting when an episode ends."""
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    out, rew = [obs], []
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append(obs)
        rew.append(r)
        if term or trunc:
            obs, _ = env.reset()
            out.append(obs)
    env.close()
    return np.array(out), np.array(rew)


def vector_stream(env_id: str, n: int, threads: int, steps: int = 60) -> np.ndarray:
    """``(steps, n, obs + 3)``: each step's observation, reward, terminated and truncated of a
    native vector env of ``env_id``'s preset with ``n`` envs on ``threads`` threads, env ``i``
    seeded ``100 + i`` and its action at step ``k`` from NumPy's generator seeded
    ``1000 i + k`` (so a row's stream does not depend on ``n``)."""
    import auv_gym
    from auv_gym.envs.vector import TrackingVectorEnv

    env = TrackingVectorEnv(n, num_threads=threads, **auv_gym.PRESETS[env_id])
    obs, _ = env.reset(seed=[100 + i for i in range(n)])
    out = [obs]
    for k in range(steps):
        a = np.stack([np.random.default_rng(1000 * i + k).uniform(-1, 1, 2) for i in range(n)]).astype(np.float32)
        obs, rew, term, trunc, _ = env.step(a)
        out.append(np.concatenate([obs, rew[:, None], term[:, None], trunc[:, None]], 1))
    env.close()
    return np.stack(out[1:])


def clone_mid_episode(env_id: str, clone: Callable[[Any], Any], before: int = 37,
                      after: int = 40) -> tuple[Any, Any, list[tuple[Any, Any]]]:
    """``gym.make(env_id).unwrapped`` reset with seed 11 and stepped ``before`` times, then
    ``clone(env)`` taken and both stepped ``after`` more times with the same actions (uniform in
    [-1, 1], NumPy's generator seeded 2). Returns the env, the clone and the pairs of their step
    results, for tests that a clone continues the episode bit for bit."""
    env = gym.make(env_id).unwrapped
    env.reset(seed=11)
    rng = np.random.default_rng(2)
    for _ in range(before):
        env.step(rng.uniform(-1, 1, 2).astype(np.float32))
    twin = clone(env)
    pairs = []
    for _ in range(after):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        pairs.append((env.step(a), twin.step(a)))
    return env, twin, pairs
