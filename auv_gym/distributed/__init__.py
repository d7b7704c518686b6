"""Running the benchmark, robustness studies and training sweeps past one process, on Ray.

Ray is optional (``pip install 'auv-gym[ray]'``); nothing here imports it until a Ray backend is
asked for. :mod:`auv_gym.distributed.chunks` (how a scenario run splits into chunks of episodes
and merges back bit for bit) needs no Ray.
"""

from __future__ import annotations

import argparse
from types import ModuleType
from typing import Any

__all__ = ["INSTALL_HINT", "RayUnavailableError", "add_backend_arguments", "backend_from_args", "require_ray"]

INSTALL_HINT = "pip install 'auv-gym[ray]' (or: pip install 'ray[default,tune]')"


class RayUnavailableError(ValueError):
    """Ray is not installed (a ``ValueError`` so that the commands report it as one line)."""


def require_ray() -> ModuleType:
    """The ``ray`` module, or :class:`RayUnavailableError` saying what to install."""
    try:
        import ray
    except ImportError as e:
        raise RayUnavailableError(f"--backend ray needs Ray, which is not installed ({e}); {INSTALL_HINT}") from e
    return ray


def add_backend_arguments(p: argparse.ArgumentParser) -> None:
    """``--backend``, ``--ray-address`` and ``--episodes-per-task`` for bench and robustness."""
    p.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="where the episodes run: this process (local, default) or Ray tasks (ray)")
    p.add_argument("--ray-address", default=None,
                   help="Ray cluster to join (e.g. 127.0.0.1:6379 or auto); default: join a running local "
                        "instance, else start one on 127.0.0.1 (only with --backend ray)")
    p.add_argument("--episodes-per-task", type=int, default=8,
                   help="episodes per Ray task for the built-in controllers, the references and, under "
                        "suite v2, SB3 agents (default 8; other trained policies run one task per scenario)")


def backend_from_args(args: argparse.Namespace) -> Any:
    """``None`` for ``--backend local``, else a started ``auv_gym.distributed.ray_backend.RayBackend``
    (use it as a context manager: it shuts down a Ray instance it started)."""
    if getattr(args, "backend", "local") != "ray":
        if getattr(args, "ray_address", None) is not None:
            raise ValueError(f"invalid --ray-address = {args.ray_address!r}: only used with --backend ray")
        return None
    require_ray()
    from auv_gym.distributed.ray_backend import RayBackend

    return RayBackend(address=args.ray_address, episodes_per_task=args.episodes_per_task)
