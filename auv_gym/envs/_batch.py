"""Shared plumbing of the native batched envs (:mod:`auv_gym.envs.vector` and
:mod:`auv_gym.wrappers.sb3`): one Rust kernel, argument checks, seeding that matches the single
env, and per-env read-only views with :class:`~auv_gym.TrackingEnv`'s query methods."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from numpy.typing import NDArray

from auv_gym import _core
from auv_gym._layout import CONTEXT_DIM, FLAG_NAMES, INFO_NAMES
from auv_gym.config import merge_config
from auv_gym.envs._view import KernelView

_UINT64_SPAN = 2**64


def kernel_seed(seed: int) -> int:
    """The kernel seed that ``TrackingEnv.reset(seed=seed)`` draws from its ``np_random``."""
    rng, _ = seeding.np_random(seed)
    return int(rng.integers(_UINT64_SPAN, dtype=np.uint64))


def _check_int(name: str, value: Any, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an int, got {type(value).__name__} {value!r}")
    if value < lo:
        raise ValueError(f"invalid {name} = {value}: must be >= {lo}")
    return int(value)


def busy_error(env: object) -> RuntimeError:
    """The error of a call that finds ``env`` in use by another thread's call."""
    return RuntimeError(
        f"{type(env).__name__} is being used from two threads at once (a call entered while another "
        "thread's step or reset was running); an env is not thread-safe: give each thread its own env"
    )


def check_max_episode_steps(max_episode_steps: Any) -> int:
    """An int >= 1 (``TypeError``/``ValueError`` otherwise)."""
    if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, int | np.integer):
        raise TypeError(f"max_episode_steps must be an int or None, got {type(max_episode_steps).__name__}")
    if max_episode_steps < 1:
        raise ValueError(f"invalid max_episode_steps = {max_episode_steps}: must be >= 1")
    return int(max_episode_steps)


def with_step_limit(kwargs: dict[str, Any], max_episode_steps: Any) -> dict[str, Any]:
    """``kwargs`` with the horizon set to ``max_episode_steps`` control periods: an explicit
    ``max_episode_steps`` is the episode length (``horizon_s = max_episode_steps * dt_s``),
    shorter or longer than the horizon it replaces, as ``gymnasium.make(id,
    max_episode_steps=N)`` gives over the single env."""
    steps = check_max_episode_steps(max_episode_steps)
    dt = float(merge_config(**kwargs)["dt_s"])
    return {**kwargs, "horizon_s": steps * dt}


def check_num_threads(num_threads: Any) -> int | None:
    """``None`` (automatic) or an int >= 1."""
    if num_threads is None:
        return None
    return _check_int("num_threads", num_threads, 1)


@dataclass(frozen=True)
class ColumnBuffers:
    """The output arrays of one batch (see :meth:`BatchKernel.column_buffers`)."""

    obs: NDArray[np.float32]
    reward: NDArray[np.float64]
    flags: NDArray[np.bool_]
    info: NDArray[np.float64]
    final_obs: NDArray[np.float32]
    final_flags: NDArray[np.bool_]
    final_info: NDArray[np.float64]
    context: NDArray[np.float64]


class BatchKernel:
    """A ``_core.Kernel`` of ``num_envs`` envs built from :class:`~auv_gym.TrackingEnv` keyword
    arguments, with the seeding state of each sub-env."""

    def __init__(self, num_envs: Any, autoreset: str, num_threads: Any, kwargs: dict[str, Any],
                 config: dict[str, Any] | None = None, max_episode_steps: Any = None) -> None:
        self.n = _check_int("num_envs", num_envs, 1)
        if max_episode_steps is not None:
            kwargs = with_step_limit(kwargs, max_episode_steps)
        # the configuration crosses into the kernel once, is validated there, and comes back
        # normalised with the values derived from it
        self.kernel = _core.Kernel(merge_config(**kwargs) if config is None else config, self.n, autoreset,
                                   check_num_threads(num_threads))
        self.config: dict[str, Any] = self.kernel.config()
        derived = self.kernel.derived()
        self.dt_s: float = derived["dt_s"]
        self.render_fps: int = derived["render_fps"]
        self.max_episode_steps: int = derived["max_steps"]
        high = np.asarray(derived["obs_bounds"], dtype=np.float32)
        self.single_observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.reward_bounds: tuple[float, float] = derived["reward_bounds"]
        #: whether sub-env ``i`` has drawn a kernel seed (a single env's first reset draws one)
        self.seeded = np.zeros(self.n, dtype=np.bool_)

    def per_env_seeds(self, seed: Any) -> list[int | None]:
        """``seed`` as one entry per sub-env, as Gymnasium's vector envs read it: ``None``,
        an int (sub-env ``i`` gets ``seed + i``) or a list of ints or ``None``."""
        if seed is None:
            return [None] * self.n
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            s = _check_int("seed", seed, 0)
            return [s + i for i in range(self.n)]
        if isinstance(seed, Sequence | np.ndarray) and not isinstance(seed, str | bytes):
            seeds = list(seed)
            if len(seeds) != self.n:
                raise ValueError(f"seed has {len(seeds)} entries, expected num_envs = {self.n} (or an int or None)")
            return [None if s is None else _check_int(f"seed[{i}]", s, 0) for i, s in enumerate(seeds)]
        raise TypeError(f"seed must be None, an int or a list of ints/None, got {type(seed).__name__}")

    def kernel_seeds(self, seeds: Sequence[int | None], mask: NDArray[np.bool_] | None = None) -> list[int | None]:
        """The kernel seed of each sub-env's reset, exactly as :meth:`TrackingEnv.reset` draws it:
        from ``np_random`` seeded with ``seeds[i]`` when given, from fresh entropy on the first
        reset, otherwise ``None`` (the env's stream continues). ``mask`` limits it to some envs."""
        out: list[int | None] = []
        fresh: np.random.Generator | None = None
        for i, s in enumerate(seeds):
            if mask is not None and not mask[i]:
                out.append(None)
            elif s is not None:
                out.append(kernel_seed(s))
                self.seeded[i] = True
            elif not self.seeded[i]:
                if fresh is None:
                    fresh = np.random.default_rng()
                out.append(int(fresh.integers(_UINT64_SPAN, dtype=np.uint64)))
                self.seeded[i] = True
            else:
                out.append(None)
        return out

    @property
    def context_in_info(self) -> bool:
        """Whether the infos carry the randomisation context (``randomization.context = "info"``)."""
        return bool(self.kernel.context_mode == "info")

    def column_buffers(self) -> ColumnBuffers:
        """Fresh output buffers for this batch (:func:`column_buffers`)."""
        return column_buffers(self.kernel, self.n)

    def view(self, i: int, render_mode: str | None = None) -> SubEnv:
        """A read-only view of sub-env ``i``."""
        return SubEnv(self, _check_index(i, self.n), render_mode)


def column_buffers(kernel: _core.Kernel, n: int) -> ColumnBuffers:
    """Fresh output buffers in the column layout of ``kernel`` (``step_cols``/``reset_*_cols``)
    for ``n`` envs: ``(n, obs_dim)`` observations, ``(n,)`` rewards, ``(len(FLAG_NAMES), n)``
    flags, ``(len(INFO_NAMES), n)`` infos, the same for the terminal data of ``same_step``, and
    ``(n, CONTEXT_DIM)`` contexts."""
    od = int(kernel.obs_dim)
    return ColumnBuffers(
        obs=np.zeros((n, od), dtype=np.float32), reward=np.zeros(n, dtype=np.float64),
        flags=np.zeros((len(FLAG_NAMES), n), dtype=np.bool_),
        info=np.zeros((len(INFO_NAMES), n), dtype=np.float64),
        final_obs=np.zeros((n, od), dtype=np.float32),
        final_flags=np.zeros((len(FLAG_NAMES), n), dtype=np.bool_),
        final_info=np.zeros((len(INFO_NAMES), n), dtype=np.float64),
        context=np.zeros((n, CONTEXT_DIM), dtype=np.float64),
    )


def _check_index(i: Any, n: int) -> int:
    j = _check_int("index", i, 0)
    if j >= n:
        raise ValueError(f"invalid index = {j}: must be < num_envs = {n}")
    return j


class SubEnv(KernelView):
    """Sub-env ``i`` of a native batch, with the attributes and query methods of
    :class:`~auv_gym.TrackingEnv` (``state``, ``elapsed_steps``, ``reference``, ``trajectory``,
    ``disturbance``, spaces, ``config``): what ``get_attr``/``env_method`` and the renderer see.
    It cannot step or reset on its own; the batch does that."""

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 20}  # noqa: RUF012

    def __init__(self, batch: BatchKernel, i: int, render_mode: str | None) -> None:
        self._batch = batch
        self._kernel = batch.kernel
        self.index = i
        self.render_mode = render_mode
        self.config = batch.config
        self.dt_s = batch.dt_s
        self.max_episode_steps = batch.max_episode_steps
        self.reward_bounds = batch.reward_bounds
        self.observation_space = batch.single_observation_space
        self.action_space = batch.single_action_space
        self.metadata = {**self.metadata, "render_fps": batch.render_fps}

    def __repr__(self) -> str:
        return f"SubEnv(index={self.index}, num_envs={self._batch.n})"
