"""RLlib recipe helpers: a PPO config on the native vector env, and an adapter that lets
``auv-gym bench`` score an RLlib checkpoint (see docs/rllib.md).

- :func:`ppo_config` builds an RLlib ``PPOConfig`` for an ``auv_gym`` id with ``num_env_runners``
  remote env runners, each stepping ``num_envs_per_env_runner`` episodes in one native batch
  (``gym_env_vectorize_mode="vector_entry_point"``: ``gymnasium.make_vec`` returns the Rust
  kernel's :class:`~auv_gym.envs.vector.TrackingVectorEnv`, not N Python envs).
- :func:`policy_from_checkpoint` loads the trained RLModule of a checkpoint as an object with
  SB3's ``predict`` (deterministic: the mean of the Gaussian, clipped to the action box), which
  ``auv_gym.benchmark.run_benchmark`` scores like any Python policy.
- ``auv_gym.distributed.rllib:checkpoint_policy`` is that object for the checkpoint named by the
  environment variable ``AUV_GYM_RLLIB_CHECKPOINT``: the ``module:attribute`` form that
  ``auv-gym bench --policy`` takes.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["CHECKPOINT_ENV", "RLlibPolicy", "checkpoint_policy", "policy_from_checkpoint", "ppo_config"]

CHECKPOINT_ENV = "AUV_GYM_RLLIB_CHECKPOINT"
#: the env id RLlib is given: "module:id" makes gymnasium import auv_gym (which registers the
#: ids) in every env-runner process before it looks the id up
ENV_PREFIX = "auv_gym:"


def ppo_config(env_id: str = "auv_gym/RandomTracking-v1", num_env_runners: int = 2, num_envs_per_env_runner: int = 4,
               vectorize_mode: str = "vector_entry_point", train_batch_size: int = 2000, seed: int = 0,
               env_config: dict[str, Any] | None = None) -> Any:
    """An RLlib ``PPOConfig`` (new API stack) for ``env_id`` on the native vector env."""
    from ray.rllib.algorithms.ppo import PPOConfig

    return (
        PPOConfig()  # type: ignore[no-untyped-call]
        .environment(ENV_PREFIX + env_id, env_config=env_config or {})
        .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=num_envs_per_env_runner,
                     gym_env_vectorize_mode=vectorize_mode, num_cpus_per_env_runner=1,
                     rollout_fragment_length="auto")
        .training(train_batch_size_per_learner=train_batch_size, minibatch_size=min(256, train_batch_size),
                   num_epochs=2, lr=3e-4, gamma=0.99)
        .debugging(seed=seed)
    )


class RLlibPolicy:
    """An RLlib checkpoint's RLModule behind SB3's ``predict`` (deterministic actions)."""

    def __init__(self, checkpoint: str | Path) -> None:
        path = Path(checkpoint)
        if not path.exists():
            raise ValueError(f"RLlib checkpoint {str(path)!r} does not exist")
        self.path = path.resolve()
        self._module: Any = None
        self.observation_space: Any = None
        self._load()

    def _load(self) -> None:
        import gymnasium as gym
        from ray.rllib.core import COMPONENT_LEARNER, COMPONENT_LEARNER_GROUP, COMPONENT_RL_MODULE, DEFAULT_MODULE_ID
        from ray.rllib.core.rl_module.rl_module import RLModule

        sub = self.path / COMPONENT_LEARNER_GROUP / COMPONENT_LEARNER / COMPONENT_RL_MODULE / DEFAULT_MODULE_ID
        try:
            self._module = RLModule.from_checkpoint(sub if sub.exists() else self.path)
        except Exception as e:  # RLlib raises various types for a folder that is not a checkpoint
            raise ValueError(f"{self.path}: not an RLlib checkpoint with a single-agent RLModule ({e})") from e
        space = getattr(self._module, "observation_space", None)
        if not isinstance(space, gym.spaces.Box):
            raise ValueError(f"{self.path}: the RLModule's observation space is {space!r}, expected a Box")
        self.observation_space = space
        self.action_space = self._module.action_space

    def __getstate__(self) -> dict[str, Any]:  # ship the path, not the torch module, to Ray workers
        return {"path": self.path}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.path = state["path"]
        self._load()

    def predict(self, observation: NDArray[np.float32], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        import torch
        from ray.rllib.core.columns import Columns

        with torch.no_grad():
            out = self._module.forward_inference({Columns.OBS: torch.as_tensor(np.asarray(observation))})
        logits = out[Columns.ACTION_DIST_INPUTS].numpy()
        n = self.action_space.shape[0]
        mean = logits[:, :n]  # a diagonal Gaussian's inputs: means, then log standard deviations
        low, high = self.action_space.low, self.action_space.high
        return np.clip(mean, low, high).astype(np.float32), state


def policy_from_checkpoint(checkpoint: str | Path) -> RLlibPolicy:
    """The policy of an RLlib checkpoint folder (``algo.save()``'s) for the benchmark."""
    return RLlibPolicy(checkpoint)


class _FromEnvironment:
    """``checkpoint_policy``: loads the checkpoint named by ``AUV_GYM_RLLIB_CHECKPOINT`` on first use."""

    def __init__(self) -> None:
        self._policy: RLlibPolicy | None = None

    def _get(self) -> RLlibPolicy:
        if self._policy is None:
            path = os.environ.get(CHECKPOINT_ENV)
            if not path:
                raise ValueError(f"set {CHECKPOINT_ENV} to the RLlib checkpoint folder to score")
            self._policy = RLlibPolicy(path)
        return self._policy

    @property
    def observation_space(self) -> Any:
        return self._get().observation_space

    def predict(self, observation: NDArray[np.float32], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        return self._get().predict(observation, state, episode_start, deterministic)


#: ``auv-gym bench --policy auv_gym.distributed.rllib:checkpoint_policy`` (with AUV_GYM_RLLIB_CHECKPOINT set)
checkpoint_policy = _FromEnvironment()
