"""The native Gymnasium vector env: all sub-envs step in one Rust call."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from auv_gym.envs._batch import INFO_NAMES, BatchKernel

__all__ = ["TrackingVectorEnv"]

_FLOAT_KEYS = INFO_NAMES
_BOOL_KEYS = ("diverged", "lost_track")
_MODES = {AutoresetMode.NEXT_STEP: "next_step", AutoresetMode.SAME_STEP: "same_step"}


class TrackingVectorEnv(VectorEnv[NDArray[np.float32], NDArray[np.float32], Any]):
    """``num_envs`` tracking envs (see :class:`auv_gym.TrackingEnv`) stepped by one batch kernel.

    ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` returns it
    for every ``auv_gym`` id; keyword arguments are those of the single env plus
    ``autoreset_mode`` (``NEXT_STEP`` by default, or ``SAME_STEP``) and ``copy`` (return
    copies of the observation buffer, default True). Sub-env ``i`` reset with ``seed`` behaves
    exactly as a single env reset with ``seed + i`` (bit-identical to a ``SyncVectorEnv``), and
    each sub-env has its own random stream. ``info`` is a dict of arrays with ``_key`` masks, as
    Gymnasium's vector envs return it.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}  # noqa: RUF012

    def __init__(self, num_envs: int = 1, *, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 copy: bool = True, render_mode: str | None = None, max_episode_steps: int | None = None,
                 **kwargs: Any) -> None:
        mode = AutoresetMode(autoreset_mode)
        if mode not in _MODES:
            raise ValueError(f"invalid autoreset_mode = {mode!r}: expected NEXT_STEP or SAME_STEP")
        if render_mode is not None:
            raise ValueError("TrackingVectorEnv does not render; use TrackingEnv(render_mode=...) for videos")
        if max_episode_steps is not None:
            raise ValueError("the episode length is set with horizon_s (the env counts its own steps)")
        self._b = BatchKernel(num_envs, _MODES[mode], **kwargs)
        self.num_envs = num_envs
        self.config = self._b.config
        self.copy = copy
        self.autoreset_mode = mode
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.render_mode = None
        high = np.asarray(self._b.kernel.obs_bounds(), dtype=np.float32)
        self.single_observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.dt_s = float(self.config["dt_s"])
        self.max_episode_steps = int(self._b.kernel.max_steps)
        self._ones = np.ones(num_envs, dtype=np.bool_)

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[NDArray[np.float32], dict[str, Any]]:
        state = None
        if options:
            unknown = set(options) - {"state"}
            if unknown:
                raise ValueError(f"unknown reset options {sorted(unknown)}; allowed: ['state']")
            state = options.get("state")
            if state is not None:
                s = np.asarray(state)
                if s.dtype.kind not in "fiu":
                    raise TypeError(f"options['state'] must hold real numbers, got dtype {s.dtype}")
                if s.shape != (6,):
                    raise ValueError(f"options['state'] must have shape (6,) = [x, y, psi, u, v, r], got {s.shape}")
                state = [float(x) for x in s]
        self._b.reset(seed, state)
        return self._out_obs(), self._infos(self._b.info, self._b.flags)

    def step(self, actions: Any) -> tuple[NDArray[np.float32], Any, Any, Any, dict[str, Any]]:
        b = self._b
        a = b.actions(actions)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            b.kernel.step(a, b.obs, b.rew, b.flags, b.info, b.final_obs, b.final_info, b.final_flags)
        else:
            b.kernel.step(a, b.obs, b.rew, b.flags, b.info)
        infos = self._infos(b.info, b.flags)
        term, trunc = b.flags[:, 0].copy(), b.flags[:, 1].copy()
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            ended = term | trunc
            if ended.any():
                final_obs = np.full(self.num_envs, None, dtype=object)
                for i in np.flatnonzero(ended):
                    final_obs[i] = b.final_obs[i].copy()
                final = self._infos(b.final_info, b.final_flags, mask=ended)
                infos["final_obs"], infos["_final_obs"] = final_obs, ended.copy()
                infos["final_info"], infos["_final_info"] = final, ended.copy()
        return self._out_obs(), b.rew.copy(), term, trunc, infos

    def _out_obs(self) -> NDArray[np.float32]:
        return self._b.obs.copy() if self.copy else self._b.obs

    def _infos(self, info: NDArray[np.float64], flags: NDArray[np.bool_],
               mask: NDArray[np.bool_] | None = None) -> dict[str, Any]:
        out: dict[str, Any] = {}
        m = self._ones if mask is None else mask
        for k, name in enumerate(_FLOAT_KEYS):
            v = info[:, k].copy()
            if mask is not None:
                v[~mask] = 0.0
            out[name], out[f"_{name}"] = v, m.copy()
        for k, name in zip((2, 3), _BOOL_KEYS, strict=True):
            f = flags[:, k].copy()
            if mask is not None:
                f[~mask] = False
            out[name], out[f"_{name}"] = f, m.copy()
        return out

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Per-env queries: ``state``, ``reference``, ``trajectory``, ``disturbance``,
        ``elapsed_steps``; any other name returns the shared attribute for every env."""
        import json

        k = self._b.kernel
        per_env: dict[str, Any] = {
            "state": lambda i: np.asarray(k.state(i)),
            "elapsed_steps": lambda i: int(k.elapsed_steps(i)),
            "reference": lambda i: np.asarray(k.reference(i, float(args[0]) if args else k.elapsed_steps(i)
                                                           * self.dt_s)),
            "trajectory": lambda i: json.loads(k.trajectory_json(i)),
            "disturbance": lambda i: dict(zip(("d_u", "d_v", "d_r", "vc_x", "vc_y"), k.medium(i), strict=True)),
        }
        if name in per_env:
            return tuple(per_env[name](i) for i in range(self.num_envs))
        if hasattr(self, name):
            attr = getattr(self, name)
            return tuple((attr(*args, **kwargs) if callable(attr) else attr) for _ in range(self.num_envs))
        raise AttributeError(f"TrackingVectorEnv has no attribute or per-env query {name!r}")

    def get_attr(self, name: str) -> tuple[Any, ...]:
        return self.call(name)
