"""A stable-baselines3 ``VecEnv`` over one native batch kernel: no Python env per sub-env.

It follows SB3's ``DummyVecEnv`` over :class:`~auv_gym.TrackingEnv` exactly (a test checks
it bit for bit): autoreset in the same step, the terminal step's info with
``terminal_observation`` and ``TimeLimit.truncated`` for the envs that ended, ``reset_infos``,
float32 rewards, and seeds given by ``venv.seed(seed)`` applied at the next reset
(sub-env ``i`` gets ``seed + i``, as ``TrackingEnv.reset(seed=seed + i)``).

>>> from auv_gym.wrappers.sb3 import make_sb3_vec_env
>>> venv = make_sb3_vec_env("auv_gym/Tracking-v0", num_envs=4, seed=0)
>>> venv.reset().shape
(4, 17)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from auv_gym.config import check_seed
from auv_gym.envs._batch import BatchKernel, SubEnv
from auv_gym.envs.tracking import _parse_options

__all__ = ["TrackingSB3VecEnv", "make_sb3_vec_env"]

_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))
_RENDER_MODES = ("rgb_array",)


class TrackingSB3VecEnv(VecEnv):
    """``num_envs`` tracking envs in one Rust kernel, as an SB3 ``VecEnv``.

    Keyword arguments are those of :class:`~auv_gym.TrackingEnv`, plus ``num_threads``
    (``None``: automatic, see :class:`~auv_gym.envs.vector.TrackingVectorEnv`) and
    ``render_mode`` (``None`` or ``"rgb_array"``). ``get_attr``, ``set_attr`` and
    ``env_method`` act on per-env views with the single env's attributes and query methods
    (``state``, ``elapsed_steps``, ``reference``, ``trajectory``, ``disturbance``, ``config``,
    ``dt_s``, spaces, ...; :class:`auv_gym.envs._batch.SubEnv`). ``env_is_wrapped`` is false:
    there is no Python env to wrap (use ``VecMonitor`` for episode statistics).
    """

    def __init__(self, num_envs: int = 1, *, num_threads: int | None = None, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in _RENDER_MODES:
            raise ValueError(f"invalid render_mode = {render_mode!r}: expected one of {list(_RENDER_MODES)} or None")
        self._b = BatchKernel(num_envs, "same_step", num_threads, kwargs)
        self._kernel = self._b.kernel
        n = self._b.n
        self.config: dict[str, Any] = self._b.config
        self.dt_s: float = self._b.dt_s
        self.max_episode_steps: int = self._b.max_episode_steps
        self._render_mode = render_mode
        self._views: list[SubEnv] | None = None
        self._renderers: list[Any] | None = None
        b = self._b.column_buffers()
        self._obs, self._rew, self._flags, self._info = b.obs, b.reward, b.flags, b.info
        self._fobs, self._fflags, self._finfo = b.final_obs, b.final_flags, b.final_info
        # context="info": each info dict carries its episode's context
        self._ctx_info = self._b.context_in_info
        self._ctx = b.context
        self._actions: NDArray[np.floating[Any]] | None = None
        super().__init__(n, self._b.single_observation_space, self._b.single_action_space)

    # --- VecEnv API --------------------------------------------------------------------

    def reset(self) -> NDArray[np.float32]:
        k = self._kernel
        kseeds = self._b.kernel_seeds(list(self._seeds))
        states = [_parse_options(o) if o else None for o in self._options]
        obs, rew, flags, info = self._obs, self._rew, self._flags, self._info
        if all(s is None for s in states):
            k.reset_all_cols(kseeds, obs, rew, flags, info)
        else:
            for i, (kseed, state) in enumerate(zip(kseeds, states, strict=True)):
                k.reset_env_cols(i, kseed, state, obs, rew, flags, info)
        self.reset_infos = _info_dicts(info, flags)
        if self._ctx_info:
            k.contexts_into(self._ctx)
            for i, d in enumerate(self.reset_infos):
                d["context"] = self._ctx[i].copy()
        self._reset_seeds()
        self._reset_options()
        if self._renderers is not None:
            for r, v in zip(self._renderers, self._sub_envs(), strict=True):
                r.reset(v)
        return obs.copy()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """As SB3's ``VecEnv.seed`` (sub-env ``i`` gets ``seed + i`` at the next reset), with the
        seed checked as the Gymnasium envs check it (:func:`auv_gym.config.check_seed`)."""
        return super().seed(check_seed(seed))

    def step_async(self, actions: np.ndarray) -> None:
        a = actions
        shape = (self.num_envs, 2)
        if not (type(a) is np.ndarray and a.dtype in _FLOATS and a.shape == shape):
            a = np.asarray(actions)
            if a.dtype.kind not in "fiu" or a.dtype.kind == "b":
                raise TypeError(f"actions must hold real numbers (float32 expected), got dtype {a.dtype}")
            if a.shape != shape:
                raise ValueError(f"actions have shape {a.shape}, expected {shape}")
            if a.dtype not in _FLOATS:
                a = a.astype(np.float64)
        self._actions = a

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        obs, rew, flags, info = self._obs, self._rew, self._flags, self._info
        self._kernel.step_cols(self._actions, obs, rew, flags, info, self._fobs, self._fflags, self._finfo)
        self._actions = None
        term, trunc = flags[0], flags[1]
        dones = term | trunc
        infos = _info_dicts(info, flags)
        if self._ctx_info:
            prev = self._ctx.copy()
            self._kernel.contexts_into(self._ctx)
            for i, d in enumerate(infos):
                d["context"] = self._ctx[i].copy()
        if dones.any():
            final = _info_dicts(self._finfo, self._fflags)
            if self._ctx_info:
                for i in np.flatnonzero(dones).tolist():
                    final[i]["context"] = prev[i]
            for i in np.flatnonzero(dones).tolist():
                # the terminal step's info (DummyVecEnv keeps it; the reset info goes to reset_infos)
                self.reset_infos[i] = infos[i]
                infos[i] = final[i]
        timeout = (trunc & ~term).tolist()
        for i, d in enumerate(infos):
            d["TimeLimit.truncated"] = timeout[i]
            if dones[i]:
                d["terminal_observation"] = self._fobs[i].copy()
        if self._renderers is not None:
            for r, v in zip(self._renderers, self._sub_envs(), strict=True):
                if v.elapsed_steps == 0:
                    r.reset(v)
                else:
                    r.record(v)
        return obs.copy(), rew.astype(np.float32), dones, infos

    def close(self) -> None:
        self._renderers = None

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(v, attr_name) for v in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for v in self._targets(indices):
            setattr(v, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        if method_name == "render":
            frames = self.get_images()
            return [frames[i] for i in self._get_indices(indices)]
        return [getattr(v, method_name)(*method_args, **method_kwargs) for v in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self._render_mode != "rgb_array":
            return [None for _ in range(self.num_envs)]
        views = self._sub_envs()
        if self._renderers is None:
            from auv_gym.render import Renderer

            self._renderers = [Renderer(v) for v in views]
        frames: list[np.ndarray | None] = [r.frame(v) for r, v in zip(self._renderers, views, strict=True)]
        return frames

    @property
    def num_threads(self) -> int:
        """Threads a step runs on."""
        return int(self._kernel.num_threads)

    # --- helpers -----------------------------------------------------------------------

    def _sub_envs(self) -> list[SubEnv]:
        if self._views is None:
            self._views = [self._b.view(i, self._render_mode) for i in range(self._b.n)]
        return self._views

    def _targets(self, indices: VecEnvIndices) -> list[SubEnv]:
        views = self._sub_envs()
        return [views[i] for i in self._get_indices(indices)]


def _info_dicts(info: NDArray[np.float64], flags: NDArray[np.bool_]) -> list[dict[str, Any]]:
    """One info dict per env from the column buffers: the single env's keys and types."""
    vals = info.T.tolist()
    div = flags[2].tolist()
    lost = flags[3].tolist()
    return [
        {"tau_u": v[0], "tau_r": v[1], "x_e": v[2], "y_e": v[3], "pos_error": v[4], "t": v[5], "diverged": d,
         "lost_track": lo}
        for v, d, lo in zip(vals, div, lost, strict=True)
    ]


def make_sb3_vec_env(env_id: str = "auv_gym/Tracking-v0", num_envs: int = 1, seed: int | None = None,
                     **kwargs: Any) -> TrackingSB3VecEnv:
    """The SB3 adapter for a registered ``auv_gym`` id: its registered keyword arguments,
    updated by ``kwargs``. ``seed`` is applied at the first reset (sub-env ``i``: ``seed + i``).

    Raises:
        ValueError: ``env_id`` is not an ``auv_gym`` tracking id.
    """
    try:
        spec = gym.spec(env_id)
    except gym.error.Error as e:
        raise ValueError(f"unknown env id {env_id!r}: {e}") from None
    if spec.entry_point != "auv_gym.envs.tracking:TrackingEnv":
        raise ValueError(f"env id {env_id!r} is not an auv_gym tracking env (entry point {spec.entry_point!r})")
    venv = TrackingSB3VecEnv(num_envs, **{**spec.kwargs, **kwargs})
    if seed is not None:
        venv.seed(seed)
    return venv
