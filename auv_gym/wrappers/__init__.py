"""Adapters of the native batch kernel to other libraries' vector-env interfaces.

- :mod:`auv_gym.wrappers.sb3`: :class:`~auv_gym.wrappers.sb3.TrackingSB3VecEnv`, a
  stable-baselines3 ``VecEnv`` (``make_sb3_vec_env(id, num_envs, seed, **kwargs)``).

stable-baselines3 (and torch) are optional: they are imported only when an adapter is used.
"""

from __future__ import annotations

__all__ = ["TrackingSB3VecEnv", "make_sb3_vec_env"]


def __getattr__(name: str) -> object:
    if name in __all__:
        from auv_gym.wrappers import sb3

        return getattr(sb3, name)
    raise AttributeError(f"module 'auv_gym.wrappers' has no attribute {name!r}")
