"""The tracking task as a native :class:`gymnasium.vector.VectorEnv`: all sub-envs live in one
Rust batch kernel, stepped in one call (no Python per sub-env)."""

from __future__ import annotations

import dataclasses
import json
import threading
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import error
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from auv_gym._layout import FLAG_NAMES, INFO_KEYS, TERMINATED, TRUNCATED, info_dict_builder, info_sources
from auv_gym.config import as_int, parse_autoreset_mode
from auv_gym.envs._batch import BatchKernel, SubEnv, busy_error
from auv_gym.envs.tracking import _parse_options
from auv_gym.metrics import EpisodeMetrics, record_metrics, saturated_steps

__all__ = ["EVAL_NAMES", "RECORD_NAMES", "TrackingVectorEnv"]

#: Per-episode results of :meth:`~auv_gym.envs.TrackingVectorEnv.evaluate_baseline`: the return
#: and the fields of the benchmark's :class:`~auv_gym.benchmark.EpisodeMetrics`.
EVAL_NAMES: tuple[str, ...] = ("return", *(f.name for f in dataclasses.fields(EpisodeMetrics)))
#: The per-step record :meth:`~auv_gym.envs.TrackingVectorEnv.evaluate_baseline` adds with ``record=True``.
RECORD_NAMES: tuple[str, ...] = ("pos_error", "tau_u", "tau_r")
_OPTION_KEYS = frozenset({"state", "reset_mask"})
_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))
_MODES = {
    AutoresetMode.NEXT_STEP: "next_step",
    AutoresetMode.SAME_STEP: "same_step",
    AutoresetMode.DISABLED: "disabled",
}


class TrackingVectorEnv(VectorEnv[NDArray[np.float32], NDArray[np.float32], NDArray[Any]]):
    """``num_envs`` copies of :class:`~auv_gym.TrackingEnv` stepped together in Rust.

    ## Description

    The sub-envs are the single env's task (same dynamics, reward, observation, termination and
    reset code: the single env is this kernel at ``n = 1``), held as struct-of-arrays in one
    Rust batch. A step is one call into Rust that releases the GIL; large batches run on
    several cores (``num_threads``). Returned by
    ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` for every
    ``auv_gym`` id.

    ## Spaces

    ``single_action_space`` is ``Box(-1, 1, (2,), float32)``, ``single_observation_space`` the
    single env's ``Box(-b, b, (17,), float32)``; ``action_space`` and ``observation_space`` are
    their batched versions (``(num_envs, 2)``, ``(num_envs, 17)``). Actions may be float32 or
    float64; NaN/inf raise ``ValueError`` and nothing is stepped.

    ## Autoreset

    ``autoreset_mode = NEXT_STEP`` (default): after a sub-env terminates or truncates, the
    next ``step`` resets it, ignores its action and returns its first observation with reward 0,
    ``terminated = truncated = False`` and the reset info. ``SAME_STEP``: the sub-env is reset
    in the step that ended it; the step returns the new first observation and the reset info
    with the step's reward and flags, and ``info["final_obs"]`` (object array),
    ``info["final_info"]`` (dict of arrays) with masks ``_final_obs``/``_final_info``.
    ``DISABLED``: the caller resets ended envs with ``reset(options={"reset_mask": mask})``.
    This is ``gymnasium.vector.SyncVectorEnv``'s behaviour over ``TrackingEnv``, bit for bit
    (``tests/test_vector.py``).

    ## Info

    A dict of arrays with the single env's keys: ``tau_u, tau_r, x_e, y_e, pos_error, t``
    (float64) and ``diverged, lost_track`` (bool), each with its mask ``_key`` (bool). Every
    sub-env reports every key, so the masks are all true; they are one shared read-only array
    (``SyncVectorEnv`` builds one writable array per key and step: same values).

    ## Seeding

    ``reset(seed=s)`` seeds sub-env ``i`` as ``TrackingEnv.reset(seed=s + i)`` would; a list
    gives one seed (or ``None``) per sub-env. Each sub-env has its own random stream (ChaCha8 in
    Rust) for its trajectories, disturbances and initial states; an unseeded reset continues it.

    ## Arguments

    | keyword | type | default | meaning |
    |---|---|---|---|
    | ``num_envs`` | int | 1 | number of sub-envs |
    | ``autoreset_mode`` | ``AutoresetMode`` or str | ``NEXT_STEP`` | see Autoreset |
    | ``copy`` | bool | True | fresh arrays; ``False``: views that the next call overwrites |
    | ``num_threads`` | int or None | None | threads per step; ``None``: automatic (see below) |
    | ``render_mode`` | str or None | None | ``"rgb_array"``: ``render()`` returns one frame per sub-env |
    | ``max_episode_steps`` | int or None | None | episode length in steps (sets ``horizon_s = N dt_s``) |
    | other keywords | | | as for :class:`~auv_gym.TrackingEnv` |

    ``num_threads=None`` steps on one thread below ``auv_gym._core.PARALLEL_MIN_ENVS`` sub-envs
    and on all cores from there on (where the measured gain starts, ``auv-gym perf``).

    >>> import gymnasium as gym, auv_gym
    >>> envs = gym.make_vec("auv_gym/Tracking-v0", num_envs=8, vectorization_mode="vector_entry_point")
    >>> obs, info = envs.reset(seed=0)
    >>> obs.shape, sorted(info)[:2]
    ((8, 17), ['_diverged', '_lost_track'])

    ## Version History

    - v0: initial release.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": ["rgb_array"],
        "render_fps": 20,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        copy: bool = True,
        num_threads: int | None = None,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        **kwargs: Any,
    ) -> None:
        mode = parse_autoreset_mode(autoreset_mode)
        if not isinstance(copy, bool):
            raise TypeError(f"copy must be a bool, got {type(copy).__name__}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"invalid render_mode = {render_mode!r}: expected one of {self.metadata['render_modes']} or None"
            )
        self._b = BatchKernel(num_envs, _MODES[mode], num_threads, kwargs, max_episode_steps=max_episode_steps)
        self._kernel = self._b.kernel
        n = self._b.n
        self.num_envs = n
        self.autoreset_mode = mode
        self.copy = copy
        self.render_mode = render_mode
        self.config: dict[str, Any] = self._b.config
        self.dt_s: float = self._b.dt_s
        self.max_episode_steps: int = self._b.max_episode_steps
        #: The per-step reward lies in ``[-(w_effort + w_smooth), w_track + w_heading]``.
        self.reward_bounds: tuple[float, float] = self._b.reward_bounds
        self.single_observation_space = self._b.single_observation_space
        self.single_action_space = self._b.single_action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.metadata = {**self.metadata, "render_fps": self._b.render_fps, "autoreset_mode": mode}
        self._same_step = mode == AutoresetMode.SAME_STEP
        b = self._b.column_buffers()
        self._obs, self._rew, self._flags, self._info = b.obs, b.reward, b.flags, b.info
        self._fobs, self._fflags, self._finfo = b.final_obs, b.final_flags, b.final_info
        # the randomisation context in the infos (context="info"): the episodes' contexts,
        # refreshed after every call (they change only at resets)
        self._ctx_info = self._b.context_in_info
        self._ctx = b.context
        # the info keys (auv_gym._layout.INFO_KEYS) and where each is read from: its row in the
        # column buffers (copy=False) or its place in step_fresh's (obs, reward, *flags, *info)
        self._info_src = src = info_sources()
        self._info_mask_keys = tuple(f"_{k}" for k in INFO_KEYS)
        self._views_nocopy = tuple(self._flags[row] if is_flag else self._info[row] for _, is_flag, row in src)
        self._infos_fresh = info_dict_builder([2 + row if is_flag else 2 + len(FLAG_NAMES) + row
                                               for _, is_flag, row in src])
        self._infos_views = info_dict_builder(range(len(src)))
        self._fresh_term, self._fresh_trunc = 2 + TERMINATED, 2 + TRUNCATED
        self._term_view, self._trunc_view = self._flags[TERMINATED], self._flags[TRUNCATED]
        # every sub-env reports every key: one all-true mask, read-only, shared by the keys
        self._mask = np.ones(n, dtype=np.bool_)
        self._mask.flags.writeable = False
        self._action_shape = (n, 2)
        self._views: list[SubEnv] | None = None
        self._renderers: list[Any] | None = None
        # lifecycle: a step needs every sub-env reset, not closed, and (DISABLED) no ended
        # episode left unreset; `_ready` caches that. `_lock` turns a second thread's call
        # into a clear error instead of a mixed step.
        self._lock = threading.Lock()
        self._started = np.zeros(n, dtype=np.bool_)
        self._ended = np.zeros(n, dtype=np.bool_)
        self._disabled = mode == AutoresetMode.DISABLED
        self._closing = False
        self._ready = False
        # DISABLED: set while a step has run in the kernel but not yet recorded its ended
        # sub-envs (a KeyboardInterrupt there leaves it set; only a full reset clears it)
        self._step_unrecorded = False

    # --- Gymnasium API -------------------------------------------------------------------

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Resets every sub-env, or those of ``options["reset_mask"]``; raises
        ``gymnasium.error.ClosedEnvironmentError`` after ``close()`` and ``RuntimeError``
        when another thread is using this env. Atomic like ``step()``: a Ctrl-C raises
        ``KeyboardInterrupt`` once every sub-env is reset; reset again then."""
        if not self._lock.acquire(blocking=False):
            raise busy_error(self)
        try:
            if self._closing:
                raise error.ClosedEnvironmentError("Cannot call reset() after close()")
            out = self._reset(seed, options)
        finally:
            self._lock.release()
        return out

    def _reset(self, seed: Any, options: dict[str, Any] | None) -> tuple[NDArray[np.float32], dict[str, Any]]:
        seeds = self._b.per_env_seeds(seed)
        state, mask = self._parse_reset_options(options)
        if isinstance(seed, int) and not isinstance(seed, bool):
            super().reset(seed=seed)
        kseeds = self._b.kernel_seeds(seeds, mask)
        obs, rew, flags, info = self._obs, self._rew, self._flags, self._info
        k = self._kernel
        if mask is None and state is None:
            k.reset_all_cols(kseeds, obs, rew, flags, info)
        else:
            for i in range(self.num_envs) if mask is None else np.flatnonzero(mask).tolist():
                k.reset_env_cols(i, kseeds[i], state, obs, rew, flags, info)
        if mask is None:
            infos = self._infos(info.copy(), flags.copy(), [self._mask] * len(INFO_KEYS))
        else:
            infos = self._masked_infos(info, flags, mask)
        if self._ctx_info:
            k.contexts_into(self._ctx)
            infos["context"] = self._ctx.copy() if mask is None else np.where(mask[:, None], self._ctx, 0.0)
            infos["_context"] = self._mask if mask is None else mask.copy()
        self._render_reset(mask)
        if mask is None:
            self._started[:] = True
            self._ended[:] = False
            self._step_unrecorded = False
        else:
            self._started |= mask
            self._ended &= ~mask
        self._ready = bool(self._started.all() and not self._ended.any() and not self._step_unrecorded)
        return (obs.copy() if self.copy else obs), infos

    def step(
        self, actions: Any
    ) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """Steps every sub-env (see Autoreset). Raises ``gymnasium.error.ResetNeeded`` before
        every sub-env has been reset and, under ``DISABLED``, while an ended sub-env waits for
        its reset; ``gymnasium.error.ClosedEnvironmentError`` after ``close()``;
        ``RuntimeError`` when another thread is using this env.

        One step is atomic: a Ctrl-C while it runs (a large batch: about 50 ms from 2**19
        sub-envs on two cores) does not stop it half-way; ``KeyboardInterrupt`` is raised as
        soon as every sub-env has stepped. That step's outputs are lost; the sub-envs are
        consistent and go on from the state it reached, except under ``DISABLED``, where the
        ended sub-envs of the lost step are unknown: the next step raises ``ResetNeeded``
        until a full ``reset()``."""
        if not self._lock.acquire(blocking=False):
            raise busy_error(self)
        try:
            if not self._ready:
                self._not_ready()
            a = actions
            if not (type(a) is np.ndarray and a.dtype in _FLOATS and a.shape == self._action_shape):
                a = self._as_actions(a)
            k = self._kernel
            if self._disabled:
                # not ready until this step's ended sub-envs are recorded below: Python raises a
                # KeyboardInterrupt that came during a long kernel call as soon as it returns
                self._ready = False
                self._step_unrecorded = True
            try:
                if self.copy:
                    # the kernel creates the output arrays and writes straight into them: no copy
                    if self._same_step:
                        out = k.step_fresh(a, self._fobs, self._fflags, self._finfo)
                    else:
                        out = k.step_fresh(a)
                    obs, rew, term, trunc = out[0], out[1], out[self._fresh_term], out[self._fresh_trunc]
                    infos = self._infos_fresh(out, self._mask)
                else:
                    obs, rew = self._obs, self._rew
                    if self._same_step:
                        k.step_cols(a, obs, rew, self._flags, self._info, self._fobs, self._fflags, self._finfo)
                    else:
                        k.step_cols(a, obs, rew, self._flags, self._info)
                    term, trunc = self._term_view, self._trunc_view
                    infos = self._infos_views(self._views_nocopy, self._mask)
            except Exception:
                # the kernel refused the step (bad actions) before stepping anything
                if self._disabled:
                    self._ready = True
                    self._step_unrecorded = False
                raise
            m = self._mask
            prev_ctx = None
            if self._ctx_info:
                if self._same_step:
                    prev_ctx = self._ctx.copy()
                k.contexts_into(self._ctx)
                infos["context"] = self._ctx.copy() if self.copy else self._ctx
                infos["_context"] = m
            if self._same_step:
                ended = term | trunc
                if ended.any():
                    self._add_final(infos, ended, prev_ctx)
            elif self._disabled:
                ended = term | trunc
                if ended.any():
                    self._ended = ended
                else:
                    self._ready = True
                self._step_unrecorded = False
            if self._renderers is not None:
                self._render_step()
            return obs, rew, term, trunc, infos
        finally:
            self._lock.release()

    def _not_ready(self) -> None:
        if self._closing:
            raise error.ClosedEnvironmentError("Cannot call step() after close()")
        if not self._started.all():
            idx = np.flatnonzero(~self._started).tolist()
            raise error.ResetNeeded(f"Cannot call step() before reset(): sub-envs {idx} were never reset")
        if self._step_unrecorded:
            raise error.ResetNeeded(
                "the last step() was interrupted before it recorded which sub-envs ended "
                "(autoreset_mode = DISABLED): reset() every sub-env before stepping"
            )
        idx = np.flatnonzero(self._ended).tolist()
        raise error.ResetNeeded(
            f"sub-envs {idx} ended their episodes (autoreset_mode = DISABLED): reset them with "
            "reset(options={'reset_mask': mask}) before stepping"
        )

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """One ``rgb_array`` frame per sub-env (``render_mode="rgb_array"``), else ``None``."""
        if self.render_mode is None:
            from gymnasium import logger

            logger.warn(
                "You are calling render method without specifying any render mode. "
                'Set render_mode="rgb_array" at construction.'
            )
            return None
        if self._renderers is None:
            from auv_gym.render import Renderer

            self._renderers = [Renderer(v) for v in self._sub_envs()]
        return tuple(r.frame(v) for r, v in zip(self._renderers, self._sub_envs(), strict=True))

    def close_extras(self, **kwargs: Any) -> None:
        """Drops the renderers; ``step`` and ``reset`` raise
        ``gymnasium.error.ClosedEnvironmentError`` from now on."""
        self._renderers = None
        self._closing = True
        self._ready = False

    # --- sub-env access (as SyncVectorEnv.call/get_attr/set_attr) ---------------------------

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Calls method ``name`` of every sub-env view (:class:`auv_gym.envs._batch.SubEnv`:
        ``reference``, ``trajectory``, ``disturbance``), or reads attribute ``name``."""
        out = []
        for v in self._sub_envs():
            attr = getattr(v, name)
            out.append(attr(*args, **kwargs) if callable(attr) else attr)
        return tuple(out)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Attribute ``name`` of every sub-env (``state``, ``elapsed_steps``, ``config``, ...)."""
        return tuple(getattr(v, name) for v in self._sub_envs())

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        """Sets attribute ``name`` on every sub-env view (a plain Python attribute: the
        kernel's configuration is fixed at construction)."""
        views = self._sub_envs()
        if not isinstance(values, list | tuple):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr got {len(values)} values, expected num_envs = {self.num_envs}")
        for v, x in zip(views, values, strict=True):
            setattr(v, name, x)

    @property
    def num_threads(self) -> int:
        """Threads a step runs on."""
        return int(self._kernel.num_threads)

    # --- batched baseline evaluation -------------------------------------------------------

    def evaluate_baseline(
        self,
        params: Mapping[str, float] | str,
        *,
        nominal: Mapping[str, float] | str | None = None,
        episodes_per_env: int = 1,
        seed: int | list[int | None] | None = None,
        settle_s: float = 10.0,
        eps_m: float = 0.1,
        success_bound_m: float = 0.5,
        record: bool = False,
    ) -> dict[str, NDArray[Any]]:
        """Scores NFTSM or NTSMC (``alpha1 = alpha2 = 0``) on ``num_envs`` copies of this env,
        ``episodes_per_env`` episodes each: the closed loop runs entirely in Rust (one call,
        GIL released, this env's threads, ``Kernel.rollout_baseline``), the metrics are the
        benchmark's. It runs on a separate kernel: this env's state is untouched.

        ``params``: every field of ``auv_core::control::ControllerParams`` (``g_x, g_y, h_x,
        h_y, alpha1, alpha2, beta1, beta2, gamma1, gamma2, k1, k2, l1, l2, phi, ue_int0,
        den_min``) as a dict or JSON. ``nominal``: the controller's model (``ModelParams``
        fields), default the paper's. ``seed``: as for :meth:`reset`; episode ``e`` of sub-env
        ``i`` is then the ``e``-th episode a single env reset with ``seed + i`` would play, the
        controller's float32 action stepping it (as :meth:`auv_gym.controllers.SlidingModeController.predict`
        gives it). ``settle_s``, ``eps_m``, ``success_bound_m``: as for a benchmark scenario
        (:class:`auv_gym.benchmark.Scenario`; the defaults are its defaults).

        Returns one ``(num_envs, episodes_per_env)`` array per name of
        :data:`~auv_gym.envs.vector.EVAL_NAMES`: ``"return"`` (the undiscounted return) and
        every field of :class:`~auv_gym.benchmark.EpisodeMetrics`, computed by
        :func:`auv_gym.benchmark.episode_metrics` (the one definition of the metrics, the
        benchmark's) from the per-step record. With ``record``, also that record
        (:data:`~auv_gym.envs.vector.RECORD_NAMES`): ``"pos_error"``
        ``(num_envs, episodes_per_env, max_episode_steps + 1)`` (``e_0`` at the reset, NaN
        after the episode's end) and ``"tau_u"``, ``"tau_r"``
        ``(num_envs, episodes_per_env, max_episode_steps)`` (the applied inputs, 0 after the
        end). The record takes 24 bytes per episode and step.

        Ctrl-C stops the evaluation within about 20 ms (``KeyboardInterrupt``). A record that
        does not fit in memory raises ``MemoryError`` naming the sizes, before any episode runs.
        """
        # the gains and the model cross as dicts (a JSON text is read first)
        params_d = json.loads(params) if isinstance(params, str) else dict(params)
        nominal_d = None if nominal is None else json.loads(nominal) if isinstance(nominal, str) else dict(nominal)
        episodes_per_env = as_int(episodes_per_env, "episodes_per_env", 1, 2**32 - 1)
        ev = BatchKernel(self.num_envs, "disabled", _threads_setting(self._kernel), {}, config=self.config)
        # a fresh kernel: every env draws a kernel seed (from `seed + i`, or fresh entropy)
        kseeds = [0 if s is None else s for s in ev.kernel_seeds(ev.per_env_seeds(seed))]
        rec, _ = ev.kernel.rollout_baseline(params_d, nominal_d, episodes_per_env, kseeds)
        n, e, k = self.num_envs, episodes_per_env, int(ev.kernel.max_steps)
        rows = n * e
        tau_u, tau_r = rec["tau_u"].reshape(rows, k), rec["tau_r"].reshape(rows, k)
        lim = self.config["limits"]
        ms = record_metrics(
            rec["pos_error"].reshape(rows, k + 1), tau_u, tau_r,
            saturated_steps(tau_u, tau_r, lim["tau_u_max_n"], lim["tau_r_max_nm"]), rec["length"].reshape(rows),
            rec["terminated"].reshape(rows), rec["diverged"].reshape(rows), rec["lost_track"].reshape(rows),
            float(self.config["dt_s"]), settle_s=settle_s, eps_m=eps_m, success_bound_m=success_bound_m,
            horizon_steps=k,
        )
        out: dict[str, NDArray[Any]] = {"return": rec["return"]}
        for f in dataclasses.fields(EpisodeMetrics):
            out[f.name] = np.array([getattr(m, f.name) for m in ms]).reshape(n, e)
        if record:
            out.update({name: rec[name] for name in RECORD_NAMES})
        return out

    # --- helpers -----------------------------------------------------------------------

    def _as_actions(self, actions: Any) -> NDArray[np.floating[Any]]:
        a = np.asarray(actions)
        if a.dtype.kind not in "fiu" or a.dtype.kind == "b":
            raise TypeError(f"actions must hold real numbers (float32 expected), got dtype {a.dtype}")
        if a.shape != self._action_shape:
            raise ValueError(f"actions have shape {a.shape}, expected {self._action_shape}")
        if a.dtype not in _FLOATS:
            a = a.astype(np.float64)
        return a

    def _infos(self, info: NDArray[np.float64], flags: NDArray[np.bool_],
               m: NDArray[np.bool_] | list[NDArray[np.bool_]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for (key, is_flag, row), mkey, mk in zip(self._info_src, self._info_mask_keys, m, strict=True):
            out[key] = flags[row] if is_flag else info[row]
            out[mkey] = mk
        return out

    def _masked_infos(self, info: NDArray[np.float64], flags: NDArray[np.bool_],
                      mask: NDArray[np.bool_]) -> dict[str, Any]:
        """Infos of only the envs in ``mask`` (zeros elsewhere), as SyncVectorEnv builds them."""
        masks = np.repeat(mask[None, :], len(INFO_KEYS), axis=0)
        return self._infos(np.where(mask, info, 0.0), flags & mask, masks)

    def _add_final(self, infos: dict[str, Any], ended: NDArray[np.bool_],
                   prev_ctx: NDArray[np.float64] | None = None) -> None:
        final_obs = np.full(self.num_envs, None, dtype=object)
        for i in np.flatnonzero(ended).tolist():
            final_obs[i] = self._fobs[i].copy()
        infos["final_obs"] = final_obs
        infos["_final_obs"] = ended.copy()
        infos["final_info"] = self._masked_infos(self._finfo, self._fflags, ended)
        if prev_ctx is not None:
            # the ended episodes' contexts (the kernel already holds the new episodes')
            infos["final_info"]["context"] = np.where(ended[:, None], prev_ctx, 0.0)
            infos["final_info"]["_context"] = ended.copy()
        infos["_final_info"] = ended.copy()

    def _parse_reset_options(self, options: Mapping[str, Any] | None) -> tuple[list[float] | None,
                                                                                 NDArray[np.bool_] | None]:
        if options is None:
            return None, None
        if not isinstance(options, Mapping):
            raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
        unknown = set(options) - _OPTION_KEYS
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; allowed: {sorted(_OPTION_KEYS)}")
        state = _parse_options({"state": options.get("state")})
        mask = options.get("reset_mask")
        if mask is None:
            return state, None
        if not isinstance(mask, np.ndarray):
            raise TypeError(f"options['reset_mask'] must be a numpy array, got {type(mask).__name__}")
        if mask.shape != (self.num_envs,):
            raise ValueError(f"options['reset_mask'] must have shape ({self.num_envs},), got {mask.shape}")
        if mask.dtype != np.bool_:
            raise TypeError(f"options['reset_mask'] must have dtype bool, got {mask.dtype}")
        if not mask.any():
            raise ValueError("options['reset_mask'] must contain at least one True value")
        return state, mask.copy()

    def _sub_envs(self) -> list[SubEnv]:
        if self._views is None:
            self._views = [self._b.view(i, self.render_mode) for i in range(self.num_envs)]
        return self._views

    def _render_reset(self, mask: NDArray[np.bool_] | None) -> None:
        if self._renderers is None:
            return
        for i, (r, v) in enumerate(zip(self._renderers, self._sub_envs(), strict=True)):
            if mask is None or mask[i]:
                r.reset(v)

    def _render_step(self) -> None:
        if self._renderers is None:
            return
        for r, v in zip(self._renderers, self._sub_envs(), strict=True):
            if v.elapsed_steps == 0:
                r.reset(v)
            else:
                r.record(v)

    def __repr__(self) -> str:
        name = self.spec.id if self.spec is not None else "auv_gym"
        return f"TrackingVectorEnv({name}, num_envs={self.num_envs})"


def _threads_setting(kernel: Any) -> int | None:
    """The thread count to give a kernel built like ``kernel``."""
    threads: int | None = kernel.__getnewargs__()[3]
    return threads
