"""A stable-baselines3 ``VecEnv`` over one native batch kernel (no Python env per sub-env).

It follows SB3's conventions: autoreset in the same step, ``terminal_observation`` and
``TimeLimit.truncated`` in the infos, seeds passed with :meth:`seed` and used at the next
reset (sub-env ``i`` gets ``seed + i``, as with a ``DummyVecEnv`` of :class:`TrackingEnv`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

import auv_gym
from auv_gym.envs._batch import INFO_NAMES, BatchKernel

__all__ = ["TrackingSB3VecEnv", "make_sb3_vec_env"]


class TrackingSB3VecEnv(VecEnv):
    """``num_envs`` tracking envs as an SB3 ``VecEnv``; keyword arguments as for
    :class:`auv_gym.TrackingEnv`. ``get_attr`` returns the shared configuration attributes
    (``config``, ``dt_s``, ``max_episode_steps``, ``render_mode``, spaces); ``env_method``
    supports the per-env queries ``state``, ``reference``, ``trajectory``, ``disturbance`` and
    ``elapsed_steps``."""

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        self._b = BatchKernel(num_envs, "same_step", **kwargs)
        high = np.asarray(self._b.kernel.obs_bounds(), dtype=np.float32)
        self.config = self._b.config
        self.dt_s = float(self.config["dt_s"])
        self.max_episode_steps = int(self._b.kernel.max_steps)
        self.render_mode: str | None = None
        self._actions: NDArray[np.floating[Any]] | None = None
        super().__init__(num_envs, spaces.Box(-high, high, dtype=np.float32),
                         spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32))

    # --- VecEnv API --------------------------------------------------------------------

    def reset(self) -> NDArray[np.float32]:
        seeds = list(self._seeds)
        self._b.reset(seeds if any(s is not None for s in seeds) else None)
        self.reset_infos = [self._info_row(self._b.info, self._b.flags, i) for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return self._b.obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = self._b.actions(actions)

    def step_wait(self) -> VecEnvStepReturn:
        b = self._b
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        b.kernel.step(self._actions, b.obs, b.rew, b.flags, b.info, b.final_obs, b.final_info, b.final_flags)
        self._actions = None
        term, trunc = b.flags[:, 0], b.flags[:, 1]
        dones = term | trunc
        infos: list[dict[str, Any]] = []
        for i in range(self.num_envs):
            if dones[i]:
                info = self._info_row(b.final_info, b.final_flags, i)
                info["terminal_observation"] = b.final_obs[i].copy()
                info["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                self.reset_infos[i] = self._info_row(b.info, b.flags, i)
            else:
                info = self._info_row(b.info, b.flags, i)
                info["TimeLimit.truncated"] = False
            infos.append(info)
        return b.obs.copy(), b.rew.astype(np.float32), dones.copy(), infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        idx = self._indices(indices)
        if attr_name in ("render_mode", "config", "dt_s", "max_episode_steps", "observation_space",
                         "action_space", "metadata"):
            value = getattr(self, attr_name) if attr_name != "metadata" else TrackingEnv_metadata()
            return [value for _ in idx]
        raise AttributeError(f"TrackingSB3VecEnv has no shared attribute {attr_name!r}")

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"cannot set {attr_name!r}: the sub-envs of the native batch share one configuration; "
            "create a new env with different keyword arguments instead"
        )

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        k = self._b.kernel
        idx = self._indices(indices)
        if method_name == "state":
            return [np.asarray(k.state(i)) for i in idx]
        if method_name == "elapsed_steps":
            return [int(k.elapsed_steps(i)) for i in idx]
        if method_name == "reference":
            t = method_args[0] if method_args else method_kwargs.get("t")
            return [np.asarray(k.reference(i, float(t) if t is not None else k.elapsed_steps(i) * self.dt_s))
                    for i in idx]
        if method_name == "trajectory":
            import json

            return [json.loads(k.trajectory_json(i)) for i in idx]
        if method_name == "disturbance":
            return [dict(zip(("d_u", "d_v", "d_r", "vc_x", "vc_y"), k.medium(i), strict=True)) for i in idx]
        raise AttributeError(f"TrackingSB3VecEnv has no per-env method {method_name!r}")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]

    # --- helpers -----------------------------------------------------------------------

    def _indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    @staticmethod
    def _info_row(info: NDArray[np.float64], flags: NDArray[np.bool_], i: int) -> dict[str, Any]:
        row = info[i].tolist()
        d: dict[str, Any] = dict(zip(INFO_NAMES, row, strict=True))
        d["diverged"] = bool(flags[i, 2])
        d["lost_track"] = bool(flags[i, 3])
        return d


def TrackingEnv_metadata() -> dict[str, Any]:
    return dict(auv_gym.TrackingEnv.metadata)


def make_sb3_vec_env(env_id: str = "auv_gym/Tracking-v0", num_envs: int = 1, seed: int | None = None,
                     **kwargs: Any) -> TrackingSB3VecEnv:
    """The SB3 adapter for a registered ``auv_gym`` id (its preset keyword arguments, updated
    by ``kwargs``); ``seed`` is applied at the first reset."""
    if env_id not in auv_gym.PRESETS:
        raise ValueError(f"unknown id {env_id!r}; expected one of {list(auv_gym.PRESETS)}")
    venv = TrackingSB3VecEnv(num_envs, **{**auv_gym.PRESETS[env_id], **kwargs})
    if seed is not None:
        venv.seed(seed)
    return venv
