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

import threading
import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from auv_gym._layout import TERMINATED, TRUNCATED, info_sources
from auv_gym.config import check_seed
from auv_gym.envs._batch import BatchKernel, SubEnv, busy_error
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
    ``dt_s``, spaces, ...; :class:`auv_gym.envs._batch.SubEnv`). ``max_episode_steps``: the
    episode length in steps (``horizon_s = N dt_s``), as for the native vector env.

    **Episode statistics.** With ``monitor=True`` (default) the adapter does what SB3's
    ``Monitor`` does for each sub-env of a ``DummyVecEnv``: the info of an episode's last step
    carries ``info["episode"] = {"r": return, "l": length, "t": seconds since construction}``,
    and ``env_is_wrapped(Monitor)`` is true, so SB3 logs ``rollout/ep_rew_mean`` and
    ``evaluate_policy`` counts whole episodes without a warning. Do not wrap it in
    ``VecMonitor`` as well (SB3 warns that the statistics are overwritten); pass
    ``monitor=False`` to do so.

    **Lifecycle.** ``step`` before the first ``reset`` raises ``gymnasium.error.ResetNeeded``
    (SB3's ``DummyVecEnv`` over ``Monitor`` raises there too); ``step`` and ``reset`` after
    ``close`` raise ``gymnasium.error.ClosedEnvironmentError``. A ``step_async``/``step_wait``
    pair or ``reset`` entered while another thread's is under way raises ``RuntimeError``.
    """

    def __init__(self, num_envs: int = 1, *, num_threads: int | None = None, render_mode: str | None = None,
                 max_episode_steps: int | None = None, monitor: bool = True, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in _RENDER_MODES:
            raise ValueError(f"invalid render_mode = {render_mode!r}: expected one of {list(_RENDER_MODES)} or None")
        if not isinstance(monitor, bool):
            raise TypeError(f"monitor must be a bool, got {type(monitor).__name__}")
        self._b = BatchKernel(num_envs, "same_step", num_threads, kwargs, max_episode_steps=max_episode_steps)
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
        # the thread whose step_async gave `_actions` (a step_wait from another raises)
        self._actions_thread: int | None = None
        self._lock = threading.Lock()
        self._started = False
        self._closed = False
        self.monitor = monitor
        self._t_start = time.time()
        self._ep_return = np.zeros(n, dtype=np.float64)
        self._ep_length = np.zeros(n, dtype=np.int64)
        super().__init__(n, self._b.single_observation_space, self._b.single_action_space)

    # --- VecEnv API --------------------------------------------------------------------

    def reset(self) -> NDArray[np.float32]:
        if not self._lock.acquire(blocking=False):
            raise busy_error(self)
        try:
            if self._closed:
                raise gym.error.ClosedEnvironmentError("Cannot call reset() after close()")
            if self._actions_thread is not None and self._actions_thread != threading.get_ident():
                raise busy_error(self)
            out = self._reset()
        finally:
            self._lock.release()
        return out

    def _reset(self) -> NDArray[np.float32]:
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
        self._ep_return[:] = 0.0
        self._ep_length[:] = 0
        self._started = True
        self._actions = None
        self._actions_thread = None
        return obs.copy()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """As SB3's ``VecEnv.seed`` (sub-env ``i`` gets ``seed + i`` at the next reset), with the
        seed checked as the Gymnasium envs check it (:func:`auv_gym.config.check_seed`)."""
        return super().seed(check_seed(seed))

    def step_async(self, actions: np.ndarray) -> None:
        if not self._lock.acquire(blocking=False):
            raise busy_error(self)
        try:
            me = threading.get_ident()
            if self._actions_thread is not None and self._actions_thread != me:
                # another thread's step_async is waiting for its step_wait
                raise busy_error(self)
            self._actions = self._check_actions(actions)
            self._actions_thread = me
        finally:
            self._lock.release()

    def _check_actions(self, actions: Any) -> NDArray[np.floating[Any]]:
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
        checked: NDArray[np.floating[Any]] = a
        return checked

    def step_wait(self) -> VecEnvStepReturn:
        if not self._lock.acquire(blocking=False):
            raise busy_error(self)
        try:
            if self._actions_thread is not None and self._actions_thread != threading.get_ident():
                raise busy_error(self)
            if self._closed:
                raise gym.error.ClosedEnvironmentError("Cannot call step() after close()")
            if not self._started:
                raise gym.error.ResetNeeded("Cannot call step() before reset()")
            if self._actions is None:
                raise RuntimeError("step_wait() called without step_async()")
            actions = self._actions
            self._actions = None
            self._actions_thread = None
            out = self._step_wait(actions)
        finally:
            self._lock.release()
        return out

    def _step_wait(self, actions: NDArray[np.floating[Any]]) -> VecEnvStepReturn:
        obs, rew, flags, info = self._obs, self._rew, self._flags, self._info
        self._kernel.step_cols(actions, obs, rew, flags, info, self._fobs, self._fflags, self._finfo)
        term, trunc = flags[TERMINATED], flags[TRUNCATED]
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
        if self.monitor:
            self._record_episodes(rew, dones, infos)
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
        """Drops the renderers; ``step`` and ``reset`` raise
        ``gymnasium.error.ClosedEnvironmentError`` from now on (closing twice is allowed)."""
        self._renderers = None
        self._closed = True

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
        """True for SB3's ``Monitor`` with ``monitor=True`` (the adapter records the episodes
        as ``Monitor`` does), false otherwise: there is no Python env to wrap."""
        wrapped = self.monitor and _is_sb3_monitor(wrapper_class)
        return [wrapped for _ in self._get_indices(indices)]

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

    def _record_episodes(self, rew: NDArray[np.float64], dones: NDArray[np.bool_], infos: list[dict[str, Any]]) -> None:
        """Accumulates the returns and lengths and adds ``info["episode"]`` at episode ends, as
        SB3's ``Monitor`` does over a single env (its return: the float64 rewards summed in
        order, rounded to 6 decimals)."""
        self._ep_return += rew
        self._ep_length += 1
        if not dones.any():
            return
        t = round(time.time() - self._t_start, 6)
        for i in np.flatnonzero(dones).tolist():
            infos[i]["episode"] = {"r": round(float(self._ep_return[i]), 6), "l": int(self._ep_length[i]), "t": t}
            self._ep_return[i] = 0.0
            self._ep_length[i] = 0

    def _sub_envs(self) -> list[SubEnv]:
        if self._views is None:
            self._views = [self._b.view(i, self._render_mode) for i in range(self._b.n)]
        return self._views

    def _targets(self, indices: VecEnvIndices) -> list[SubEnv]:
        views = self._sub_envs()
        return [views[i] for i in self._get_indices(indices)]


def _info_dicts(info: NDArray[np.float64], flags: NDArray[np.bool_]) -> list[dict[str, Any]]:
    """One info dict per env from the column buffers: the single env's keys and types."""
    # the columns of auv_gym._layout.INFO_KEYS as Python lists, then one dict per env
    cols = [(flags[row] if is_flag else info[row]).tolist() for _, is_flag, row in _INFO_SOURCES]
    return [dict(zip(_INFO_KEYS, vals, strict=True)) for vals in zip(*cols, strict=True)]


_INFO_SOURCES = info_sources()
_INFO_KEYS = tuple(k for k, _, _ in _INFO_SOURCES)


def _is_sb3_monitor(wrapper_class: Any) -> bool:
    from stable_baselines3.common.monitor import Monitor

    # as DummyVecEnv over Monitor answers: true for Monitor and the classes it derives from
    return isinstance(wrapper_class, type) and issubclass(Monitor, wrapper_class)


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
