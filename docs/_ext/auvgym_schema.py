"""The configuration schema as the kernel sees it, read by asking the kernel.

Nothing here restates a default or a range: the fields and defaults come from the documents the
Rust kernel returns (``default_config``, ``check_config`` of the presets and of the
examples below), and each range is the one the kernel's validation enforces, read from the error
it raises for a value far outside (the message users see). The only hand-written facts are the
units of field names that carry no unit suffix (:data:`UNITS`) and the example specs of the kinds
that have no preset (:data:`KIND_EXAMPLES`, inputs only: their values appear nowhere). A field
the kernel has and this module cannot give a unit, or a documented kind the kernel no longer
accepts, raises, so the generated tables cannot drift from the code.
"""

from __future__ import annotations

import copy
import json
import math
import re
import typing
from dataclasses import dataclass
from typing import Any

from auv_gym import _core
from auv_gym import config as cfgmod
from auv_gym import randomization as rndmod

#: Unit of a field by its name's suffix (longest suffix first).
SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_kgm2_s", "kg m²/s"),
    ("_kgm2", "kg m²"),
    ("_kg_s", "kg/s"),
    ("_kg", "kg"),
    ("_m_s2", "m/s²"),
    ("_m_s", "m/s"),
    ("_rad_s", "rad/s"),
    ("_1_m", "1/m"),
    ("_rad", "rad"),
    ("_nm", "N m"),
    ("_hz", "Hz"),
    ("_m", "m"),
    ("_n", "N"),
    ("_s", "s"),
)
#: Units of fields whose names carry none (channel ``u``/``v`` accelerations are m/s², ``r`` rad/s²).
UNITS: dict[str, str] = {
    "d_u": "m/s²", "d_v": "m/s²", "d_r": "rad/s²",
    "amp_u": "m/s²", "amp_v": "m/s²", "amp_r": "rad/s²",
    "sigma_u": "m/s²", "sigma_v": "m/s²", "sigma_r": "rad/s²",
    "mean_u": "m/s²", "mean_v": "m/s²", "mean_r": "rad/s²",
    "w_track": "-", "w_heading": "-", "w_effort": "-", "w_smooth": "-", "w_fine": "-",
    "scale": "- (relative)", "lo": "- (relative)", "hi": "- (relative)", "std": "- (relative)",
    "clip": "- (relative)", "intensity_min": "-", "num_harmonics": "count", "num_legs": "count",
    "first_turn_left": "-", "substeps": "count", "delay_steps": "control periods",
    "kind": "-", "source": "-", "heading": "-", "context": "-", "observation": "-", "numerics": "-",
}

#: Kinds without a named preset: a valid spec of each, only to ask the kernel for the kind's
#: fields, defaults and ranges.
KIND_EXAMPLES: dict[str, dict[str, dict[str, Any]]] = {
    "accel": {
        "none": {"kind": "none"},
        "constant": {"kind": "constant", "d_u": 0.1, "d_v": 0.0, "d_r": 0.05},
        "uniform_constant": {"kind": "uniform_constant", "d_u": [-0.1, 0.1], "d_v": [0.0, 0.0], "d_r": [0.0, 0.1]},
        "piecewise_constant": {"kind": "piecewise_constant", "d_u": [-0.1, 0.1], "d_v": [0.0, 0.0],
                               "d_r": [0.0, 0.1], "mean_dwell_s": 10.0},
        "sinusoidal": {"kind": "sinusoidal", "amp_u": [0.0, 0.1], "amp_v": [0.0, 0.0], "amp_r": [0.0, 0.1],
                       "freq_hz": [0.01, 0.1]},
        "gauss_markov": {"kind": "gauss_markov", "sigma_u": 0.1, "sigma_v": 0.03, "sigma_r": 0.1, "tau_s": 5.0},
    },
    "current": {
        "none": {"kind": "none"},
        "constant": {"kind": "constant", "speed_m_s": 0.1, "direction_rad": 0.0},
        "random": {"kind": "random", "speed_m_s": [0.0, 0.2], "direction_rad": [-3.0, 3.0]},
    },
    "scale": {
        "fixed": {"kind": "fixed", "scale": 1.0},
        "uniform": {"kind": "uniform", "lo": 0.9, "hi": 1.1},
        "normal": {"kind": "normal", "std": 0.1, "clip": 0.3},
    },
}

#: What the top-level keyword arguments are, and where each lives in the configuration.
KEYWORDS: dict[str, tuple[str, str]] = {
    "trajectory": ("trajectory", "the reference: a preset name of TRAJECTORY_PRESETS, ``random`` or a dict"),
    "disturbance": ("disturbance", "constant disturbance accelerations: ``none``, ``paper``, ``random`` or a dict"),
    "init": ("init", "the initial-state distribution: ``random``, ``paper`` or a dict"),
    "params": ("params", "the plant's parameters: ``paper``, ``prestero`` or a partial dict"),
    "reward": ("reward", "reward weights (partial dict)"),
    "envelope": ("envelope", "velocity envelope: beyond it a step counts as diverged (partial dict)"),
    "randomization": ("randomization", "domain randomisation: a preset name, a .json/.toml path or a dict"),
    "observation": ("observation", "``base`` (17 components) or ``extended`` (27)"),
    "tau_u_max_n": ("limits.tau_u_max_n", "surge thrust limit: action 1.0 is this thrust"),
    "tau_r_max_nm": ("limits.tau_r_max_nm", "yaw moment limit: action 1.0 is this moment"),
    "dt_s": ("dt_s", "control period (the action is held over it)"),
    "substeps": ("substeps", "RK4 steps per control period"),
    "horizon_s": ("horizon_s", "episode length: truncation after round(horizon_s / dt_s) steps"),
    "lost_track_m": ("lost_track_m", "termination distance from the reference"),
    "numerics": ("numerics", "``legacy`` (versions 0 and 1) or ``portable`` (version 2): platform-independent, "
                 "vectorised numerics of the random reference, start and randomisation"),
    "task_version": ("", "0 to 5, applied before the other keywords (TASK_VERSIONS)"),
}


def unit_of(name: str) -> str:
    if name in UNITS:
        return UNITS[name]
    for suffix, unit in SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    raise ValueError(f"no unit known for configuration field {name!r}: add it to docs/_ext/auvgym_schema.py UNITS")


def _validate(cfg: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = _core.check_config(cfg)[0]
    return out


def _get(doc: dict[str, Any], path: tuple[str, ...]) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def _set(doc: dict[str, Any], path: tuple[str, ...], value: Any) -> None:
    for p in path[:-1]:
        doc = doc[p]
    doc[path[-1]] = value


def _delete(doc: dict[str, Any], path: tuple[str, ...]) -> None:
    for p in path[:-1]:
        doc = doc[p]
    del doc[path[-1]]


_MESSAGE = re.compile(r"invalid ([\w.\[\]]+) = .*?: (must .*)$", re.S)
_INTERVAL = re.compile(r"[\[(]\s*-?[0-9.e+\-]+\s*,\s*-?[0-9.e+\-]+\s*[\])]")


def _constraint(cfg: dict[str, Any], path: tuple[str, ...], value: Any) -> str | None:
    """The kernel's message for ``value`` at ``path``, reduced to its constraint, or None when the
    value is accepted. A rejection that names another field is not this field's range."""
    trial = copy.deepcopy(cfg)
    _set(trial, path, value)
    try:
        _validate(trial)
    except ValueError as e:
        m = _MESSAGE.match(str(e))
        if m is None:
            raise ValueError(f"unexpected validation message for {'.'.join(path)}: {e}") from e
        named, tail = m.group(1), m.group(2).strip()
        # the kernel names the field as the user writes it (trajectory.radius_m for
        # trajectory={"kind": "circle", "radius_m": ...}): the same leaf, maybe a shorter prefix
        if named.rsplit(".", 1)[-1] != path[-1]:
            return None
        tail = tail.removeprefix("must be ").strip()
        if " with " in tail:  # "a range [lo, hi] of finite values with -100 <= lo <= hi <= 100"
            return tail.split(" with ", 1)[1]
        m = _INTERVAL.search(tail)
        return _NUMBER.sub(_nice_number, m.group(0) if m else tail)
    return None


_NUMBER = re.compile(r"-?\d+\.\d{7,}")


def _nice_number(m: re.Match[str]) -> str:
    x = float(m.group(0))
    for k, name in ((1, "π"), (2, "2π")):
        if abs(abs(x) - k * math.pi) < 1e-12:
            return ("-" if x < 0 else "") + name
    return f"{x:.6g}"


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if v == math.pi:
            return "π"
        if v == -math.pi:
            return "-π"
        if v == math.pi / 4:
            return "π/4"
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return json.dumps(v) if isinstance(v, str) else str(v)


def _type_of(v: Any) -> str:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, int):
        return "int"
    if isinstance(v, float):
        return "float"
    if isinstance(v, str):
        return "str"
    if isinstance(v, list) and len(v) == 2:
        return "[lo, hi]"
    raise TypeError(f"unexpected configuration value {v!r}")


def _range(cfg: dict[str, Any], path: tuple[str, ...]) -> str:
    v = _get(cfg, path)
    if isinstance(v, bool):
        return "true or false"
    if isinstance(v, str):
        return "-"
    if isinstance(v, int):
        c = _constraint(cfg, path, 10**9)
        return c if c is not None else "integer >= 0"
    probes: list[Any]
    if isinstance(v, list):
        probes = [[v[0], 1e9], [-1e9, v[1]]]
    else:
        probes = [1e9, -1e9]
    found = [c for c in (_constraint(cfg, path, p) for p in probes) if c is not None]
    if not found:
        return "any finite value"
    text = found[0] if len(set(found)) == 1 else "; ".join(dict.fromkeys(found))
    return f"lo, hi in {text}, lo <= hi" if isinstance(v, list) and _INTERVAL.fullmatch(text) else text


@dataclass
class Field:
    name: str
    type: str
    default: str
    range: str
    unit: str


def fields_of(cfg: dict[str, Any], path: tuple[str, ...], defaults_from: str = "value") -> list[Field]:
    """The leaf fields of the sub-document at ``path`` of a valid configuration ``cfg``.

    ``defaults_from="value"``: the value in ``cfg`` is the default (the kernel's defaults);
    ``"kernel"``: the default is what the kernel fills in when the field is left out, or
    ``required``.
    """
    sub = _get(cfg, path)
    out: list[Field] = []
    for name, v in sub.items():
        if name == "kind":
            continue
        p = (*path, name)
        if isinstance(v, dict):
            raise TypeError(f"{'.'.join(p)} is a table; document it with its own fields_of call")
        if defaults_from == "value":
            default = _fmt(v)
        else:
            trial = copy.deepcopy(cfg)
            _delete(trial, p)
            try:
                default = _fmt(_get(_validate(trial), p))
            except ValueError as e:
                if "missing field" not in str(e):
                    raise
                default = "required"
        out.append(Field(name, _type_of(v), default, _range(cfg, p), unit_of(name)))
    return out


def base_config() -> dict[str, Any]:
    return cfgmod.default_config()


def with_at(path: tuple[str, ...], spec: Any, base: dict[str, Any] | None = None) -> dict[str, Any]:
    """A valid configuration with ``spec`` at ``path``, normalised by the kernel."""
    cfg = copy.deepcopy(base) if base is not None else base_config()
    _set(cfg, path, copy.deepcopy(spec))
    return _validate(cfg)


def kinds_of(section: str) -> dict[str, dict[str, Any]]:
    """``{kind: a valid spec}`` of one configuration section with several kinds."""
    if section in ("trajectory", "disturbance", "init"):
        # what a partial dict of each kind is filled from: the per-kind defaults where the
        # configuration module declares them, else the first preset of that kind
        declared = getattr(cfgmod, f"{section.upper()}_DEFAULTS", None)
        if declared is not None:
            return {kind: {"kind": kind, **dict(spec)} for kind, spec in declared.items()}
        presets = {"trajectory": cfgmod.TRAJECTORY_PRESETS, "disturbance": cfgmod.DISTURBANCE_PRESETS,
                   "init": cfgmod.INIT_PRESETS}[section]
        kinds: dict[str, dict[str, Any]] = {}
        for spec in presets.values():
            kinds.setdefault(spec["kind"], dict(spec))
        return kinds
    return KIND_EXAMPLES[section]


def typed_dict_fields(td: Any) -> dict[str, str]:
    """Field name -> the annotation of a TypedDict, as text."""
    hints = typing.get_type_hints(td)
    return {k: _annot(v) for k, v in hints.items()}


def _annot(t: Any) -> str:
    origin = typing.get_origin(t)
    if origin is typing.Literal:
        return " | ".join(json.dumps(a) for a in typing.get_args(t))
    if origin is not None and typing.get_args(t):
        args = ", ".join(_annot(a) for a in typing.get_args(t))
        name = getattr(origin, "__name__", str(origin))
        if name in ("UnionType", "Union"):
            return " | ".join(_annot(a) for a in typing.get_args(t))
        return f"{name}[{args}]"
    return getattr(t, "__name__", str(t))


__all__ = ["KEYWORDS", "KIND_EXAMPLES", "Field", "base_config", "fields_of", "kinds_of", "rndmod",
           "typed_dict_fields", "unit_of", "with_at"]
