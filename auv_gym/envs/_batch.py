"""Shared plumbing of the batched envs: one Rust kernel, preallocated buffers, and seeding that
matches the single env (sub-env ``i`` behaves as ``TrackingEnv.reset(seed=seed + i)``)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from numpy.typing import NDArray

from auv_gym import _core
from auv_gym.config import build_config

OBS_DIM = int(_core.OBS_DIM)
INFO_NAMES: tuple[str, ...] = tuple(_core.INFO_NAMES)
_UINT64_SPAN = 2**64


class BatchKernel:
    """A ``_core.Kernel`` of ``n`` envs with its output buffers and per-env ``np_random``."""

    def __init__(self, num_envs: int, autoreset: str, **kwargs: Any) -> None:
        if not isinstance(num_envs, int) or isinstance(num_envs, bool):
            raise TypeError(f"num_envs must be an int, got {type(num_envs).__name__}")
        if num_envs < 1:
            raise ValueError(f"invalid num_envs = {num_envs}: must be >= 1")
        self.config: dict[str, Any] = build_config(**kwargs)
        self.n = num_envs
        self.kernel = _core.Kernel(json.dumps(self.config), num_envs, autoreset)
        self.obs = np.zeros((num_envs, OBS_DIM), dtype=np.float32)
        self.rew = np.zeros(num_envs, dtype=np.float64)
        self.flags = np.zeros((num_envs, 4), dtype=np.bool_)
        self.info = np.zeros((num_envs, len(INFO_NAMES)), dtype=np.float64)
        self.final_obs = np.zeros_like(self.obs)
        self.final_info = np.zeros_like(self.info)
        self.final_flags = np.zeros_like(self.flags)
        self.np_randoms: list[np.random.Generator | None] = [None] * num_envs

    def reset(self, seed: int | Sequence[int | None] | None = None,
              state: Sequence[float] | None = None) -> None:
        """Resets every env. ``seed``: an int (env ``i`` gets ``seed + i``), a list (one per
        env, ``None`` continues that env's stream), or ``None``. Like the single env, a new
        kernel seed is drawn from the env's ``np_random`` when it is seeded or on its first reset."""
        if seed is None:
            seeds: list[int | None] = [None] * self.n
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(self.n)]
        elif isinstance(seed, bool):
            raise TypeError("seed must be an int, a list of ints/None, or None")
        else:
            seeds = list(seed)
            if len(seeds) != self.n:
                raise ValueError(f"seed list has length {len(seeds)}, expected num_envs = {self.n}")
        kseeds: list[int | None] = []
        for i, s in enumerate(seeds):
            if s is not None or self.np_randoms[i] is None:
                self.np_randoms[i], _ = seeding.np_random(s)
                rng = self.np_randoms[i]
                assert rng is not None
                kseeds.append(int(rng.integers(_UINT64_SPAN, dtype=np.uint64)))
            else:
                kseeds.append(None)
        if state is None and all(k is not None for k in kseeds):
            self.kernel.reset_all([int(k) for k in kseeds if k is not None], self.obs, self.rew, self.flags,
                                  self.info)
        elif state is None and all(k is None for k in kseeds):
            self.kernel.reset_all(None, self.obs, self.rew, self.flags, self.info)
        else:
            pinned = None if state is None else [float(x) for x in state]
            for i, k in enumerate(kseeds):
                self.kernel.reset_env(i, k, pinned, self.obs, self.rew, self.flags, self.info)

    def actions(self, actions: Any) -> NDArray[np.floating[Any]]:
        """Validates a batch of actions: shape ``(n, 2)``, real dtype, C-contiguous."""
        a = actions
        if not (type(a) is np.ndarray and a.dtype in (np.float32, np.float64)):
            a = np.asarray(actions)
            if a.dtype.kind not in "fiu":
                raise TypeError(f"actions must hold real numbers (float32 expected), got dtype {a.dtype}")
            a = a.astype(np.float64)
        if a.shape != (self.n, 2):
            raise ValueError(f"actions have shape {a.shape}, expected ({self.n}, 2)")
        if not a.flags.c_contiguous:
            a = np.ascontiguousarray(a)
        out: NDArray[np.floating[Any]] = a
        return out
