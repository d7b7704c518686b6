"""Domain randomisation: the configuration schema, named presets, JSON/TOML round trips.

The schema mirrors the Rust ``RandomizationConfig`` (``rust/core/src/disturbances``) field for
field; the Rust side validates it (every invalid field raises ``ValueError`` naming the dotted
field path, the value and the allowed range), this module only types it and reads/writes it.
Every field is optional: what is missing is off.

.. code-block:: python

    import gymnasium as gym
    env = gym.make("auv_gym/RandomTracking-v0", randomization={
        "current": {"kind": "random", "speed_m_s": [0.0, 0.3], "direction_rad": [-3.14159, 3.14159]},
        "obs_noise": {"pos_std_m": 0.05},
        "actuator": {"lag_tau_s": 0.2, "delay_steps": 1},
        "params": {"m_kg": {"kind": "uniform", "lo": 0.9, "hi": 1.1}},
        "context": "info",
    })

What each part does (see the Rust docs for the exact models and draw orders):

- ``accel``: disturbance accelerations ``d_u, d_v, d_r`` (kinds ``none``, ``constant``,
  ``uniform_constant``, ``piecewise_constant``, ``sinusoidal``, ``gauss_markov``), added to
  those of the task's ``disturbance``;
- ``current``: an irrotational ocean current in the inertial frame that enters the kinematics
  through the relative velocity (``none``, ``constant``, ``random`` with optional slow
  Gauss-Markov variation of speed and direction);
- ``obs_noise``: white Gaussian noise on the observed position, heading, body velocities and
  yaw rate (the reward and the dynamics use the true state);
- ``actuator``: a first-order lag (``lag_tau_s``) and an input delay of ``delay_steps`` control
  periods between the (saturated) command and the plant;
- ``params``: per-episode relative scaling of every plant parameter (``fixed``, ``uniform``,
  ``normal``); the controllers keep the nominal model;
- ``context``: ``"off"`` (default), ``"info"`` (``info["context"]``) or ``"observation"`` (the
  22 values of :data:`CONTEXT_NAMES` appended to the observation, CARL-style).
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, TypedDict

import tomli_w

from auv_gym import _core
from auv_gym._checks import plain

__all__ = [
    "CONTEXT_NAMES",
    "PRESETS",
    "ActuatorSpec",
    "CurrentSpec",
    "DisturbanceSpec",
    "NoiseSpec",
    "ParamRandomization",
    "RandomizationConfig",
    "ScaleDist",
    "dumps_json",
    "dumps_toml",
    "load",
    "loads",
    "resolve",
]

#: The context vector's components, in order (22 values).
CONTEXT_NAMES: tuple[str, ...] = tuple(_core.CONTEXT_NAMES)


class DisturbanceSpec(TypedDict, total=False):
    """``{"kind": ...}`` plus the kind's fields: ``constant`` (``d_u, d_v, d_r``),
    ``uniform_constant`` and ``piecewise_constant`` (``[lo, hi]`` ranges ``d_u, d_v, d_r``,
    the latter with ``mean_dwell_s``), ``sinusoidal`` (ranges ``amp_u, amp_v, amp_r``,
    ``freq_hz``, offsets ``mean_*``), ``gauss_markov`` (``sigma_u, sigma_v, sigma_r``,
    ``tau_s``, means ``mean_*``). Accelerations in m/s² (``*_r`` in rad/s²). The means
    ``mean_*`` default to 0; every other field of the kind is required (the kernel names a
    missing one), and ``none`` takes no fields (another one raises ``ValueError``). The task's
    own ``disturbance=`` takes only the first three kinds, with the defaults of
    :data:`auv_gym.config.DISTURBANCE_DEFAULTS`."""

    kind: Literal["none", "constant", "uniform_constant", "piecewise_constant", "sinusoidal", "gauss_markov"]
    d_u: float | list[float]
    d_v: float | list[float]
    d_r: float | list[float]
    mean_dwell_s: float
    amp_u: list[float]
    amp_v: list[float]
    amp_r: list[float]
    freq_hz: list[float]
    sigma_u: float
    sigma_v: float
    sigma_r: float
    tau_s: float
    mean_u: float
    mean_v: float
    mean_r: float


class CurrentSpec(TypedDict, total=False):
    """``none``; ``constant`` (``speed_m_s``, ``direction_rad``: where the water flows to);
    ``random`` (ranges ``speed_m_s``, ``direction_rad``; optional ``speed_sigma_m_s``,
    ``speed_tau_s``, ``direction_sigma_rad``, ``direction_tau_s``)."""

    kind: Literal["none", "constant", "random"]
    speed_m_s: float | list[float]
    direction_rad: float | list[float]
    speed_sigma_m_s: float
    speed_tau_s: float
    direction_sigma_rad: float
    direction_tau_s: float


class NoiseSpec(TypedDict, total=False):
    """Standard deviations of the measurement noise (0 = none)."""

    pos_std_m: float
    heading_std_rad: float
    vel_std_m_s: float
    yaw_rate_std_rad_s: float


class ActuatorSpec(TypedDict, total=False):
    """First-order lag time constant [s] (0 = none) and input delay [control steps]."""

    lag_tau_s: float
    delay_steps: int


class ScaleDist(TypedDict, total=False):
    """``fixed`` (``scale``, default 1), ``uniform`` (``lo``, ``hi``) or ``normal`` (``std``,
    ``clip``) relative scale of one parameter."""

    kind: Literal["fixed", "uniform", "normal"]
    scale: float
    lo: float
    hi: float
    std: float
    clip: float


class ParamRandomization(TypedDict, total=False):
    """One scale distribution per plant parameter (missing ones stay nominal)."""

    m_kg: ScaleDist
    iz_kgm2: ScaleDist
    xu_kg_s: ScaleDist
    yv_kg_s: ScaleDist
    nr_kgm2_s: ScaleDist
    xu_dot_kg: ScaleDist
    yv_dot_kg: ScaleDist
    nr_dot_kgm2: ScaleDist


class RandomizationConfig(TypedDict, total=False):
    """The whole schema (``randomization=`` of the envs)."""

    context: Literal["off", "info", "observation"]
    accel: DisturbanceSpec
    current: CurrentSpec
    obs_noise: NoiseSpec
    actuator: ActuatorSpec
    params: ParamRandomization


_FIELDS = ("context", "accel", "current", "obs_noise", "actuator", "params")


def _uniform(lo: float, hi: float) -> ScaleDist:
    return {"kind": "uniform", "lo": lo, "hi": hi}


#: Named configurations. ``"dr"`` is the training distribution of
#: ``auv_gym/RandomTrackingDR-v0`` (on top of RandomTracking-v0's random constant disturbances):
#: slowly varying disturbance accelerations, a current of up to 0.2 m/s with slow variation,
#: navigation-grade measurement noise, a 0.1 s actuator lag with one step of delay, and
#: +-10 % (inertia) / +-20 % (damping, added mass) parameter mismatch.
PRESETS: dict[str, RandomizationConfig] = {
    "none": {},
    "dr": {
        "accel": {"kind": "gauss_markov", "sigma_u": 0.1, "sigma_v": 0.03, "sigma_r": 0.1, "tau_s": 5.0},
        "current": {"kind": "random", "speed_m_s": [0.0, 0.2], "direction_rad": [-math.pi, math.pi],
                    "speed_sigma_m_s": 0.02, "speed_tau_s": 60.0, "direction_sigma_rad": 0.1,
                    "direction_tau_s": 60.0},
        "obs_noise": {"pos_std_m": 0.02, "heading_std_rad": 0.01, "vel_std_m_s": 0.01, "yaw_rate_std_rad_s": 0.005},
        "actuator": {"lag_tau_s": 0.1, "delay_steps": 1},
        "params": {
            "m_kg": _uniform(0.9, 1.1), "iz_kgm2": _uniform(0.9, 1.1),
            "xu_kg_s": _uniform(0.8, 1.2), "yv_kg_s": _uniform(0.8, 1.2), "nr_kgm2_s": _uniform(0.8, 1.2),
            "xu_dot_kg": _uniform(0.8, 1.2), "yv_dot_kg": _uniform(0.8, 1.2), "nr_dot_kgm2": _uniform(0.8, 1.2),
        },
    },
}


def resolve(spec: str | Mapping[str, Any] | None, base: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The randomisation dict for ``spec``: a preset name (:data:`PRESETS`), a path to a
    ``.json``/``.toml`` file, or a dict whose fields replace those of ``base`` (default: all
    off). Passed to ``gymnasium.make``, it replaces the registered id's randomisation; to
    extend a preset, merge it: ``randomization={**PRESETS["dr"], "context": "observation"}``.
    Types are checked here; ranges by the kernel.

    Raises:
        TypeError: a field of the wrong type.
        ValueError: an unknown preset, field or file.
    """
    if spec is None:
        return {}
    if isinstance(spec, str | Path):
        text = str(spec)
        if text in PRESETS:
            return copy.deepcopy(dict(PRESETS[text]))
        if text.endswith((".json", ".toml")):
            return load(text)
        raise ValueError(f"invalid randomization = {text!r}: expected one of {sorted(PRESETS)}, a .json/.toml "
                         "path or a dict")
    if not isinstance(spec, Mapping):
        raise TypeError(f"randomization must be a preset name, a path or a dict, got {type(spec).__name__}")
    unknown = sorted(set(spec) - set(_FIELDS), key=str)
    if unknown:
        raise ValueError(f"invalid randomization field(s) {unknown}: expected some of {list(_FIELDS)}")
    given: dict[str, Any] = plain(spec, "randomization")  # a checked copy, before anything recurses
    for part in ("accel", "current"):
        sub = given.get(part)
        if isinstance(sub, Mapping) and sub.get("kind") == "none" and len(sub) > 1:
            extra = sorted(k for k in sub if k != "kind")
            raise ValueError(f"invalid randomization.{part}.{extra[0]}: not a field of kind 'none' (it takes no "
                             "other fields)")
    out: dict[str, Any] = plain(base, "randomization") if base is not None else {}
    out.update(given)
    return out


def loads(text: str, fmt: Literal["json", "toml"] = "json", source: str = "randomization document") -> dict[str, Any]:
    """Parses a randomisation document (JSON or TOML), checking its types.

    Raises:
        ValueError: malformed JSON/TOML (naming ``source`` and the line), a document that is
            not a table, or one that nests too deeply; as :func:`resolve` otherwise.
    """
    if fmt not in ("json", "toml"):
        raise ValueError(f"invalid fmt = {fmt!r}: expected 'json' or 'toml'")
    try:
        data: Any = json.loads(text) if fmt == "json" else tomllib.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{source}: invalid JSON at line {e.lineno}, column {e.colno}: {e.msg}") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{source}: invalid TOML: {e}") from None
    except RecursionError:
        raise ValueError(f"{source}: nests too deeply to be a randomization document") from None
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: a randomization document must be a table/object, got {type(data).__name__}")
    # a whole TaskConfig document (or a train config) may hold it under "randomization"
    if "randomization" in data and isinstance(data["randomization"], Mapping):
        data = data["randomization"]
    return resolve(data)


def load(path: str | Path) -> dict[str, Any]:
    """Reads a ``.json`` or ``.toml`` randomisation file."""
    p = Path(path)
    if p.suffix not in (".json", ".toml"):
        raise ValueError(f"invalid randomization file {str(p)!r}: expected a .json or .toml file")
    if not p.is_file():
        raise ValueError(f"invalid randomization file {str(p)!r}: no such file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"invalid randomization file {str(p)!r}: cannot read it as UTF-8 text ({e})") from None
    return loads(text, "json" if p.suffix == ".json" else "toml", source=f"randomization file {str(p)!r}")


def dumps_json(cfg: Mapping[str, Any]) -> str:
    """The configuration as JSON (what the kernel reads)."""
    return json.dumps(cfg, indent=1, allow_nan=False) + "\n"


def dumps_toml(cfg: Mapping[str, Any]) -> str:
    """The configuration as TOML (``tomllib.loads(dumps_toml(c)) == c``), written by ``tomli-w``.

    Raises:
        ValueError: a NaN or infinite number (TOML could write it; the kernel would reject it).
        TypeError: a value TOML cannot hold (``None``, an object).
    """
    _check_finite(cfg, "randomization")
    return tomli_w.dumps(cfg)


def _check_finite(value: Any, path: str) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"cannot write {path} = {value} to TOML: not a finite number")
    if isinstance(value, Mapping):
        for k, v in value.items():
            _check_finite(v, f"{path}.{k}")
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            _check_finite(v, f"{path}[{i}]")
