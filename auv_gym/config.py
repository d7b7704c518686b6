"""Task configuration: named presets and the keyword arguments of the envs.

The Rust kernel owns the defaults (``auv_gym._core.default_config_json()``) and validates
every range; this module maps keyword arguments onto that configuration, fills partial
sub-dicts from named presets, and rejects wrong *types* with ``TypeError`` before anything
reaches Rust. Range errors come back from Rust as ``ValueError`` naming the field, the value
and the allowed range.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping
from typing import Any

from auv_gym import _core

__all__ = [
    "DISTURBANCE_PRESETS",
    "INIT_PRESETS",
    "PARAMS_PRESETS",
    "TASK_VERSIONS",
    "TRAJECTORY_PRESETS",
    "build_config",
    "default_config",
]

#: The paper's line (cases 1 and 3): x_d = 0.5 t + 1, y_d = 0.25 t + 0.5.
PAPER_LINE: dict[str, Any] = {
    "kind": "line",
    "x0_m": 1.0,
    "y0_m": 0.5,
    "speed_m_s": math.hypot(0.5, 0.25),
    "direction_rad": math.atan2(0.25, 0.5),
}

#: Named reference trajectories. A dict passed as ``trajectory=`` with a ``kind`` key is filled
#: from the preset of that kind (``"line"``, ``"circle"``, ``"lemniscate"``, ``"lawnmower"``),
#: so only the fields that differ need to be given.
TRAJECTORY_PRESETS: dict[str, dict[str, Any]] = {
    "paper_line": PAPER_LINE,
    "line": PAPER_LINE,
    "paper_circle": {"kind": "circle", "cx_m": 0.0, "cy_m": 0.0, "radius_m": 1.0, "omega_rad_s": 1.0,
                     "phase_rad": 0.0},
    # Realistic radius for a REMUS-class vehicle: 5 m at 0.75 m/s (yaw rate 0.15 rad/s).
    "circle": {"kind": "circle", "cx_m": 0.0, "cy_m": 0.0, "radius_m": 5.0, "omega_rad_s": 0.15,
               "phase_rad": 0.0},
    # Figure-eight 20 m x 8 m, one lap in about 105 s, peak speed about 0.75 m/s.
    "lemniscate": {"kind": "lemniscate", "cx_m": 0.0, "cy_m": 0.0, "half_width_m": 10.0, "height_m": 8.0,
                   "omega_rad_s": 0.06, "phase_rad": 0.0},
    # Survey: 20 m legs 6 m apart at 0.75 m/s; turn duration (35/16) d / V = 17.5 s keeps the
    # speed within [0.89 V, V] in the turns (Lawnmower::natural_turn_duration_s).
    "lawnmower": {"kind": "lawnmower", "x0_m": 0.0, "y0_m": 0.0, "direction_rad": 0.0, "leg_length_m": 20.0,
                  "spacing_m": 6.0, "speed_m_s": 0.75, "num_legs": 4, "turn_duration_s": 17.5,
                  "first_turn_left": True},
}

#: Named disturbance settings.
DISTURBANCE_PRESETS: dict[str, dict[str, Any]] = {
    "none": {"kind": "none"},
    # The paper's robustness case (SPEC §6 case 3).
    "paper": {"kind": "constant", "d_u": 0.7, "d_v": 0.0, "d_r": 0.45},
    # The training distribution of RandomTracking-v0: constants drawn per episode.
    "random": {"kind": "uniform_constant", "d_u": [-0.5, 0.5], "d_v": [-0.1, 0.1], "d_r": [-0.3, 0.3]},
}

#: Named initial-state distributions.
INIT_PRESETS: dict[str, dict[str, Any]] = {
    "paper": {"kind": "fixed", "x_m": 0.0, "y_m": 0.0, "psi_rad": 0.0, "u_m_s": 0.0, "v_m_s": 0.0,
              "r_rad_s": 0.0},
    "random": {"kind": "random", "pos_offset_max_m": 1.0, "heading_offset_max_rad": math.pi / 4,
               "u_min_m_s": 0.0, "u_max_m_s": 0.5},
}

#: Named model parameter sets (the paper's and Prestero's REMUS values).
PARAMS_PRESETS: dict[str, dict[str, float]] = {
    "paper": {"m_kg": 30.48, "iz_kgm2": 3.45, "xu_kg_s": -8.8065, "yv_kg_s": -65.5457, "nr_kgm2_s": -6.7352,
              "xu_dot_kg": -0.93, "yv_dot_kg": -35.5, "nr_dot_kgm2": -35.5},
}
PARAMS_PRESETS["prestero"] = {**PARAMS_PRESETS["paper"], "nr_dot_kgm2": -4.88}

_SCALARS = ("tau_u_max_n", "tau_r_max_nm", "dt_s", "horizon_s", "lost_track_m")


def default_config() -> dict[str, Any]:
    """The default configuration (``auv_gym/Tracking-v0``) as a plain dict."""
    cfg: dict[str, Any] = json.loads(_core.default_config_json())
    return cfg


def _is_number(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


#: Fields whose values are names (strings), and the allowed names where Python checks them.
_NAME_FIELDS: dict[str, tuple[str, ...] | None] = {
    "kind": None, "source": None, "heading": None, "observation": None,
    "context": ("off", "info", "observation"),
}
#: Fields whose values are integers >= 0 (the rest are real numbers).
_INT_FIELDS = ("substeps", "delay_steps")


def check_types(value: Any, path: str) -> None:
    """Types only, for a configuration or any part of it (ranges are the kernel's): names are
    strings (:data:`_NAME_FIELDS`), ``first_turn_left`` a bool, :data:`_INT_FIELDS` integers
    >= 0, every other leaf a finite real number (or a list of them).

    Raises:
        TypeError: a value of the wrong type, naming its dotted path.
        ValueError: a non-finite number, a negative integer or an unknown context name.
    """
    if isinstance(value, Mapping):
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{path}: keys must be strings, got {k!r}")
            sub = f"{path}.{k}" if path else k
            if k in _NAME_FIELDS:
                if not isinstance(v, str):
                    raise TypeError(f"{sub} must be a string, got {type(v).__name__} {v!r}")
                allowed = _NAME_FIELDS[k]
                if allowed is not None and v not in allowed:
                    raise ValueError(f"invalid {sub} = {v!r}: expected one of {list(allowed)}")
            elif k == "first_turn_left":
                if not isinstance(v, bool):
                    raise TypeError(f"{sub} must be a bool, got {type(v).__name__} {v!r}")
            elif k in _INT_FIELDS:
                if not isinstance(v, int) or isinstance(v, bool):
                    raise TypeError(f"{sub} must be an int, got {type(v).__name__} {v!r}")
                if v < 0:
                    raise ValueError(f"invalid {sub} = {v}: must be an integer >= 0")
            else:
                check_types(v, sub)
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            check_types(v, f"{path}[{i}]")
    elif not _is_number(value):
        raise TypeError(f"{path} must be a real number, got {type(value).__name__} {value!r}")
    elif not math.isfinite(value):
        raise ValueError(f"invalid {path} = {value}: must be finite")


def _named(presets: Mapping[str, Mapping[str, Any]], name: str, field: str) -> dict[str, Any]:
    if name not in presets:
        raise ValueError(f"invalid {field} = {name!r}: expected one of {sorted(presets)} or a dict")
    return copy.deepcopy(dict(presets[name]))


def _trajectory(spec: Any) -> dict[str, Any]:
    if isinstance(spec, str):
        if spec == "random":
            return {"source": "random", "family": default_family()}
        return {"source": "fixed", "trajectory": _named(TRAJECTORY_PRESETS, spec, "trajectory")}
    if not isinstance(spec, Mapping):
        raise TypeError(f"trajectory must be a preset name or a dict, got {type(spec).__name__}")
    spec = dict(spec)
    if spec.get("source") == "random":
        family = {**default_family(), **dict(spec.get("family", {}))}
        return {**spec, "family": family}
    if "source" in spec:
        if spec["source"] != "fixed":
            raise ValueError(f"invalid trajectory.source = {spec['source']!r}: expected 'fixed' or 'random'")
        return {"source": "fixed", "trajectory": _trajectory(spec["trajectory"])["trajectory"]}
    kind = spec.get("kind")
    if not isinstance(kind, str):
        raise TypeError("trajectory dict needs a string 'kind' (line, circle, lemniscate, lawnmower)")
    base = _named(TRAJECTORY_PRESETS, kind, "trajectory.kind")
    return {"source": "fixed", "trajectory": {**base, **spec}}


def default_family() -> dict[str, Any]:
    """The random-trajectory family of ``RandomTracking-v0``."""
    fam: dict[str, Any] = json.loads(_core.default_random_family_json())
    return fam


def _merge_named(value: Any, presets: Mapping[str, Mapping[str, Any]], field: str,
                 base: Mapping[str, Any] | None = None) -> dict[str, Any]:
    if isinstance(value, str):
        return _named(presets, value, field)
    if not isinstance(value, Mapping):
        raise TypeError(f"{field} must be a preset name or a dict, got {type(value).__name__}")
    value = dict(value)
    kind = value.get("kind")
    if isinstance(kind, str):
        same = [p for p in presets.values() if p.get("kind") == kind]
        start = dict(same[0]) if same else {}
        if base is not None and base.get("kind") == kind:
            start = dict(base)
        return {**start, **value}
    return {**(dict(base) if base is not None else {}), **value}


#: What each task version changes over the kernel's defaults (version 0). Version 1 (the
#: ``-v1`` ids): the extended observation (27 components: the reference in the body frame,
#: the course error, along/cross-track errors) and the reward's heading term on the hull's
#: heading rather than the course; with them PPO stops spinning the vehicle and tracks like
#: an underactuated vehicle (baselines/README.md, "Why v1").
TASK_VERSIONS: dict[int, dict[str, Any]] = {
    0: {},
    1: {"observation": "extended", "reward": {"heading": "body"}},
}


def build_config(base: Mapping[str, Any] | None = None, **kwargs: Any) -> dict[str, Any]:
    """The full configuration dict for keyword arguments, merged over ``base`` (default:
    :func:`default_config`). Validated by the Rust kernel.

    Keyword arguments: ``trajectory`` (preset name or dict), ``disturbance`` (``"none"``,
    ``"paper"``, ``"random"`` or dict), ``params`` (``"paper"``, ``"prestero"`` or a partial
    dict), ``init`` (``"paper"``, ``"random"`` or dict), ``reward`` and ``envelope`` (partial
    dicts), ``randomization`` (a preset name of :data:`auv_gym.randomization.PRESETS`, a
    ``.json``/``.toml`` path, or a dict whose fields replace the base's; see
    :mod:`auv_gym.randomization`), ``observation`` (``"base"``: 17 components, or
    ``"extended"``: 27), ``task_version`` (0 or 1, applied first: :data:`TASK_VERSIONS`), and
    the scalars ``tau_u_max_n``, ``tau_r_max_nm``, ``dt_s``, ``substeps``,
    ``horizon_s``, ``lost_track_m``.

    Raises:
        TypeError: an unknown keyword or a value of the wrong type.
        ValueError: a value outside its allowed range (the message names the field).
    """
    cfg = copy.deepcopy(dict(base)) if base is not None else default_config()
    version = kwargs.pop("task_version", 0)
    if isinstance(version, bool) or not isinstance(version, int):
        raise TypeError(f"task_version must be an int, got {type(version).__name__} {version!r}")
    if version not in TASK_VERSIONS:
        raise ValueError(f"invalid task_version = {version}: must be one of {sorted(TASK_VERSIONS)}")
    for key, value in TASK_VERSIONS[version].items():
        cfg[key] = {**cfg[key], **value} if isinstance(value, Mapping) else value
    for key, value in kwargs.items():
        if key == "trajectory":
            cfg["trajectory"] = _trajectory(value)
        elif key == "disturbance":
            cfg["disturbance"] = _merge_named(value, DISTURBANCE_PRESETS, "disturbance")
        elif key == "init":
            cfg["init"] = _merge_named(value, INIT_PRESETS, "init", cfg["init"])
        elif key == "params":
            cfg["params"] = _merge_named(value, PARAMS_PRESETS, "params", cfg["params"])
        elif key == "observation":
            if not isinstance(value, str):
                raise TypeError(f"observation must be a string ('base' or 'extended'), got {type(value).__name__}")
            if value not in ("base", "extended"):
                raise ValueError(f"invalid observation = {value!r}: expected 'base' (17 components) or 'extended' (27)")
            cfg["observation"] = value
        elif key == "randomization":
            from auv_gym.randomization import resolve

            cfg["randomization"] = resolve(value, cfg.get("randomization"))
        elif key in ("reward", "envelope"):
            if not isinstance(value, Mapping):
                raise TypeError(f"{key} must be a dict, got {type(value).__name__}")
            cfg[key] = {**cfg[key], **dict(value)}
            heading = cfg[key].get("heading", "course") if key == "reward" else "course"
            if isinstance(heading, str) and heading not in ("course", "body"):
                raise ValueError(f"invalid reward.heading = {heading!r}: expected 'course' or 'body'")
        elif key in ("tau_u_max_n", "tau_r_max_nm"):
            if not _is_number(value):
                raise TypeError(f"{key} must be a real number, got {type(value).__name__} {value!r}")
            cfg["limits"][key] = float(value)
        elif key == "substeps":
            if not isinstance(value, int) or isinstance(value, bool):
                raise TypeError(f"substeps must be an int, got {type(value).__name__} {value!r}")
            cfg["substeps"] = value
        elif key in _SCALARS:
            if not _is_number(value):
                raise TypeError(f"{key} must be a real number, got {type(value).__name__} {value!r}")
            cfg[key] = float(value)
        else:
            raise TypeError(f"unexpected keyword argument {key!r}")
    if isinstance(cfg.get("substeps"), int) and cfg["substeps"] < 0:
        raise ValueError(f"invalid substeps = {cfg['substeps']}: must be an integer in [1, 1000]")
    check_types(cfg, "")  # names every non-finite number too, so the JSON below is valid
    validated: dict[str, Any] = json.loads(_core.validate_config_json(json.dumps(cfg, allow_nan=False)))
    return validated
