"""Adapters of the native batch to other libraries' vector-env interfaces."""

from __future__ import annotations

__all__ = ["TrackingSB3VecEnv", "make_sb3_vec_env"]


def __getattr__(name: str) -> object:
    # stable-baselines3 (and torch) are optional: import them only when the adapter is used
    if name in __all__:
        from auv_gym.wrappers import sb3

        return getattr(sb3, name)
    raise AttributeError(name)
