"""The reference agents shipped inside the package, by name.

Each agent is a folder ``auv_gym/agents/<name>/`` of package data, as ``auv-gym train`` wrote
it: ``model.zip`` (the stable-baselines3 model), ``vecnormalize.pkl`` (the observation
normalisation statistics), ``run.json`` (the run record: command, config, versions, hardware,
wall time) and ``evaluations.csv`` (the held-out score during training). The files are found
with :mod:`importlib.resources`, so they work from an installed wheel as from a checkout.

``auv-gym bench`` scores every shipped agent by default, and a name is a policy spec wherever
one is taken (``auv-gym bench --policy ppo_v1_seed0``, :func:`auv_gym.benchmark.load_policy`).
Scoring an agent needs stable-baselines3 (``pip install 'auv-gym[sb3]'``).

>>> from auv_gym import agents
>>> "ppo_v1_seed0" in agents.names()
True
>>> agents.info("ppo_v1_seed0")["env"]
'auv_gym/RandomTracking-v1'
"""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from auv_gym.benchmark.policies import PolicySpec

__all__ = ["REQUIRED_FILES", "evaluations", "info", "load", "names", "path"]

#: The files every shipped agent folder holds.
REQUIRED_FILES: tuple[str, ...] = ("model.zip", "vecnormalize.pkl", "run.json", "evaluations.csv")


def _root() -> Path:
    root = resources.files(__name__)
    if not isinstance(root, Path):
        # a zip import or another loader without real files: SB3 and pickle need file paths
        raise RuntimeError(f"auv_gym.agents is not installed as files on disk ({root!r}); "
                           "install auv-gym from a wheel or a source checkout")
    return root


def names() -> list[str]:
    """The names of the shipped agents, sorted (e.g. ``ppo_seed0``, ``ppo_v1_seed0``,
    ``sac_v1_seed0``): every folder of the package's ``agents`` directory."""
    return sorted(p.name for p in _root().iterdir()
                  if p.is_dir() and not p.name.startswith(("_", ".")))


def path(name: str) -> Path:
    """The folder of the shipped agent ``name``, inside the installed package.

    Raises:
        ValueError: ``name`` is not a shipped agent (the message lists the known ones), or its
            folder lacks one of :data:`REQUIRED_FILES`.
    """
    known = names()
    if name not in known:
        raise ValueError(f"unknown agent {name!r}: expected one of {', '.join(known)}")
    folder = _root() / name
    missing = [f for f in REQUIRED_FILES if not (folder / f).is_file()]
    if missing:
        raise ValueError(f"shipped agent {name!r} is incomplete: {folder} lacks {', '.join(missing)}")
    return folder


def info(name: str) -> dict[str, Any]:
    """The run record (``run.json``) of the shipped agent ``name``: the training command, the
    resolved config, the versions, the hardware and the wall time.

    Raises:
        ValueError: unknown or incomplete agent, or a ``run.json`` that is not a JSON object.
    """
    f = path(name) / "run.json"
    try:
        record = json.loads(f.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ValueError(f"{f}: not valid JSON ({e})") from e
    if not isinstance(record, dict):
        raise ValueError(f"{f}: expected a JSON object, got {type(record).__name__}")
    return record


def evaluations(name: str) -> list[dict[str, float | str]]:
    """The held-out evaluations logged while ``name`` trained (``evaluations.csv``): one
    ``{"timesteps", "heldout_score", "heldout_rms_error_m"}`` row per evaluation, in order,
    plus, for runs from training config version 2, ``"wall_time_s"`` (training time so far;
    NaN when not measured) and ``"suite"`` (the suite's name, a string).

    Raises:
        ValueError: unknown or incomplete agent, or a malformed file.
    """
    f = path(name) / "evaluations.csv"
    lines = f.read_text(encoding="utf-8").split()
    header = lines[0].split(",") if lines else []
    rows: list[dict[str, float | str]] = []
    for i, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        if len(cells) != len(header):
            raise ValueError(f"{f}:{i}: {len(cells)} fields, expected {len(header)} ({','.join(header)})")
        try:
            rows.append({k: v if k == "suite" else (math.nan if v == "" and k == "wall_time_s" else float(v))
                         for k, v in zip(header, cells, strict=True)})
        except ValueError as e:
            raise ValueError(f"{f}:{i}: {e}") from e
    return rows


def load(name: str) -> PolicySpec:
    """The shipped agent ``name`` as a benchmark policy (scored under its own name, e.g.
    ``ppo_v1_seed0``), with its VecNormalize statistics applied to the observations. The model
    archive is loaded here, so an unreadable agent fails now rather than mid-benchmark, and
    every scenario's policy shares it.

    Raises:
        ValueError: unknown or incomplete agent, or an unreadable model archive.
    """
    from auv_gym.benchmark.policies import sb3_policy_spec

    return sb3_policy_spec(path(name) / "model.zip", name)
