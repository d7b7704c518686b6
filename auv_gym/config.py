"""Task configuration: named presets and the keyword arguments of the envs.

The Rust kernel owns the defaults (``auv_gym._core.default_config()``), the types and every
range; this module maps keyword arguments onto that configuration (:func:`merge_config`),
fills the fields a partial sub-dict leaves out with the defaults of its ``kind``
(:data:`DISTURBANCE_DEFAULTS`, :data:`TRAJECTORY_DEFAULTS`, :data:`INIT_DEFAULTS`) and rejects
fields the kind does not take with ``ValueError``. The dict then crosses into Rust once, as
Python objects (no JSON text), and is validated there once (:func:`check_config`): a wrong
type raises ``TypeError``, a value out of range ``ValueError``, each naming the field's dotted
path (``trajectory.trajectory.num_legs``), the value and the allowed range; the normalised
configuration comes back with the values derived from it (episode length, observation and
reward bounds, render fps). The ``TypedDict`` :class:`TaskConfig` and its parts describe the
schema; a test compares their fields with the kernel's (:func:`schema_diff`).

Scalars follow one rule everywhere (:func:`as_real`, :func:`as_int`, :func:`check_seed`): a real
number is any :class:`numbers.Real` (Python or NumPy scalars, ``np.float32`` included), an
integer any :class:`numbers.Integral` (``np.int64`` included); ``bool`` is neither.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from typing import Any, Literal, TypedDict, get_args, get_type_hints, is_typeddict

from gymnasium.vector import AutoresetMode

# the type checks and scalar rules live in a leaf module (no import cycle with randomization);
# they stay importable from here, where they have always been
from auv_gym import _core
from auv_gym._checks import _NAME_FIELDS, _U32_MAX, _brief, as_int, as_real, check_seed, fmt_num
from auv_gym._checks import MAX_DEPTH as MAX_DEPTH
from auv_gym._checks import check_types as check_types
from auv_gym._checks import plain as plain
from auv_gym.randomization import DisturbanceSpec, RandomizationConfig, resolve

__all__ = [
    "DISTURBANCE_DEFAULTS",
    "DISTURBANCE_PRESETS",
    "INIT_DEFAULTS",
    "INIT_PRESETS",
    "PARAMS_PRESETS",
    "TASK_VERSIONS",
    "TRAJECTORY_DEFAULTS",
    "TRAJECTORY_PRESETS",
    "EnvelopeDict",
    "InitDict",
    "LimitsDict",
    "MemberSourceDict",
    "MixtureMemberDict",
    "ModelParamsDict",
    "RandomCircleFamilyDict",
    "RandomFamilyDict",
    "RewardDict",
    "TaskConfig",
    "TrajectoryDict",
    "TrajectorySourceDict",
    "as_int",
    "as_real",
    "build_config",
    "check_config",
    "check_seed",
    "default_config",
    "fmt_num",
    "merge_config",
    "parse_autoreset_mode",
    "schema_diff",
    "typed_fields",
]

class TrajectoryDict(TypedDict, total=False):
    """A concrete trajectory: ``{"kind": ...}`` plus the kind's fields (see
    :data:`TRAJECTORY_DEFAULTS`; ``random_smooth`` is what a random family draws, as
    ``TrackingEnv.trajectory`` returns it)."""

    kind: Literal["line", "circle", "lemniscate", "lawnmower", "random_smooth"]
    x0_m: float
    y0_m: float
    speed_m_s: float
    direction_rad: float
    cx_m: float
    cy_m: float
    radius_m: float
    omega_rad_s: float
    phase_rad: float
    half_width_m: float
    height_m: float
    leg_length_m: float
    spacing_m: float
    num_legs: int
    turn_duration_s: float
    first_turn_left: bool
    num_harmonics: int
    along_amp_m: list[float]
    along_omega_rad_s: list[float]
    along_phase_rad: list[float]
    lateral_amp_m: list[float]
    lateral_omega_rad_s: list[float]
    lateral_phase_rad: list[float]


class RandomFamilyDict(TypedDict, total=False):
    """The family random smooth references are drawn from (``auv_gym.config.default_family()``)."""

    speed_min_m_s: float
    speed_max_m_s: float
    accel_max_m_s2: float
    curvature_max_1_m: float
    num_harmonics: int
    period_min_s: float
    period_max_s: float
    intensity_min: float


class RandomCircleFamilyDict(TypedDict, total=False):
    """The family random circles are drawn from (``{"source": "random_circle", "family": ...}``;
    the fields left out take the kernel's defaults: radius 1 to 10 m, rim speed 0.4 to
    1.2 m/s)."""

    radius_min_m: float
    radius_max_m: float
    speed_min_m_s: float
    speed_max_m_s: float


class MemberSourceDict(TypedDict, total=False):
    """A mixture member's source: any source but a mixture."""

    source: Literal["fixed", "random", "random_circle"]
    trajectory: TrajectoryDict
    family: RandomFamilyDict | RandomCircleFamilyDict


class MixtureMemberDict(TypedDict):
    """One member of a mixture: its relative weight in (0, 1e6] and its source."""

    weight: float
    spec: MemberSourceDict


class TrajectorySourceDict(TypedDict, total=False):
    """``{"source": "fixed", "trajectory": ...}``, ``{"source": "random", "family": ...}``,
    ``{"source": "random_circle", "family": ...}`` or ``{"source": "mixture", "members":
    [{"weight": ..., "spec": ...}, ...]}`` (1 to 8 members, none a mixture)."""

    source: Literal["fixed", "random", "random_circle", "mixture"]
    trajectory: TrajectoryDict
    family: RandomFamilyDict | RandomCircleFamilyDict
    members: list[MixtureMemberDict]


class ModelParamsDict(TypedDict):
    """The plant's parameters (:data:`PARAMS_PRESETS`)."""

    m_kg: float
    iz_kgm2: float
    xu_kg_s: float
    yv_kg_s: float
    nr_kgm2_s: float
    xu_dot_kg: float
    yv_dot_kg: float
    nr_dot_kgm2: float


class LimitsDict(TypedDict):
    """Actuator limits [N], [N m]."""

    tau_u_max_n: float
    tau_r_max_nm: float


class EnvelopeDict(TypedDict):
    """The operating envelope of the body velocities."""

    u_max_m_s: float
    v_max_m_s: float
    r_max_rad_s: float


class RewardDict(TypedDict, total=False):
    """The reward's weights and scale, and what its heading term compares."""

    w_track: float
    w_heading: float
    w_effort: float
    w_smooth: float
    track_scale_m: float
    heading: Literal["course", "body"]
    w_fine: float
    fine_scale_m: float


class InitDict(TypedDict, total=False):
    """The initial-state distribution (:data:`INIT_DEFAULTS`)."""

    kind: Literal["random", "fixed"]
    pos_offset_max_m: float
    heading_offset_max_rad: float
    u_min_m_s: float
    u_max_m_s: float
    x_m: float
    y_m: float
    psi_rad: float
    u_m_s: float
    v_m_s: float
    r_rad_s: float


class TaskConfig(TypedDict, total=False):
    """The whole task configuration, as :func:`build_config` returns it and the kernel reads
    it (the Rust schema ``auv_core::task::TaskConfig``; :func:`schema_diff` compares the two)."""

    trajectory: TrajectorySourceDict
    disturbance: DisturbanceSpec
    params: ModelParamsDict
    limits: LimitsDict
    dt_s: float
    substeps: int
    horizon_s: float
    lost_track_m: float
    envelope: EnvelopeDict
    reward: RewardDict
    init: InitDict
    randomization: RandomizationConfig
    observation: Literal["base", "extended", "integral"]
    numerics: Literal["legacy", "portable"]
    streams: Literal["per_env", "counter"]
    normals: Literal["double", "single"]


def _typed_dicts(annotation: Any) -> list[Any]:
    """The ``TypedDict`` classes an annotation names (itself, or the members of a union)."""
    if is_typeddict(annotation):
        return [annotation]
    return [a for a in get_args(annotation) if is_typeddict(a)]


def typed_fields(root: Any = None, path: str = "") -> dict[str, set[str]]:
    """The fields of the ``TypedDict`` ``root`` (default :class:`TaskConfig`) and of every
    ``TypedDict`` inside it, by dotted path (``""`` is the top level), as
    ``_core.config_fields()`` lists the Rust schema's."""
    root = TaskConfig if root is None else root
    hints = get_type_hints(root)
    out: dict[str, set[str]] = {path: set(hints)}
    for name, annotation in hints.items():
        for sub in _typed_dicts(annotation):
            for p, fields in typed_fields(sub, f"{path}.{name}" if path else name).items():
                out.setdefault(p, set()).update(fields)
    return out


def schema_diff(rust: Mapping[str, Any] | None = None, typed: Mapping[str, set[str]] | None = None) -> list[str]:
    """Where the Python ``TypedDict`` classes (:func:`typed_fields`) and the Rust schema
    (``_core.config_fields()``) differ, one line per path; empty when they agree."""
    rust_fields = {p: set(f) for p, f in (_core.config_fields() if rust is None else rust).items()}
    typed_map = typed_fields() if typed is None else {p: set(f) for p, f in typed.items()}
    out = []
    for p in sorted(set(rust_fields) | set(typed_map)):
        r, t = rust_fields.get(p), typed_map.get(p)
        where = p or "(top level)"
        if r is None:
            out.append(f"{where}: a TypedDict that the Rust schema does not have")
        elif t is None:
            out.append(f"{where}: in the Rust schema ({sorted(r)}) but no TypedDict describes it")
        elif r != t:
            out.append(f"{where}: only in Rust {sorted(r - t)}, only in the TypedDict {sorted(t - r)}")
    return out


#: The paper's line (cases 1 and 3): x_d = 0.5 t + 1, y_d = 0.25 t + 0.5.
PAPER_LINE: dict[str, Any] = {
    "kind": "line",
    "x0_m": 1.0,
    "y0_m": 0.5,
    # hypot(0.5, 0.25) and atan2(0.25, 0.5), correctly rounded: literals (the bits of the Rust
    # kernel's `Line::PAPER`), not Python's `math`, whose results come from the C library
    "speed_m_s": 0.5590169943749475,
    "direction_rad": 0.4636476090008061,
}

#: Named reference trajectories. A dict passed as ``trajectory=`` with a ``kind`` key takes the
#: fields it leaves out from :data:`TRAJECTORY_DEFAULTS` (the preset named after the kind).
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

#: The defaults of each trajectory kind. A ``trajectory=`` dict with ``"kind": k`` takes the
#: fields it leaves out from ``TRAJECTORY_DEFAULTS[k]``; a field not listed there raises
#: ``ValueError``. ``line``: the paper's line (from (1, 0.5) m at 0.559 m/s, direction
#: atan2(0.25, 0.5)); ``circle``: centre (0, 0), radius 5 m, 0.15 rad/s, phase 0;
#: ``lemniscate``: centre (0, 0), 20 m x 8 m, 0.06 rad/s, phase 0; ``lawnmower``: from (0, 0)
#: along x, 4 legs of 20 m, 6 m apart, 0.75 m/s, 17.5 s turns, first turn left.
TRAJECTORY_DEFAULTS: dict[str, dict[str, Any]] = {
    k: {f: v for f, v in TRAJECTORY_PRESETS[k].items() if f != "kind"}
    for k in ("line", "circle", "lemniscate", "lawnmower")
}

#: The defaults of each disturbance kind (``disturbance=`` dicts): a dict with ``"kind": k``
#: takes the fields it leaves out from ``DISTURBANCE_DEFAULTS[k]``, and a field not listed
#: there raises ``ValueError``. ``none``: no fields; ``constant``: ``d_u = d_v = d_r = 0``
#: (m/s², rad/s²); ``uniform_constant``: each range ``[0, 0]`` (no disturbance on a channel
#: that is not given). The time-varying kinds belong in ``randomization.accel``.
DISTURBANCE_DEFAULTS: dict[str, dict[str, Any]] = {
    "none": {},
    "constant": {"d_u": 0.0, "d_v": 0.0, "d_r": 0.0},
    "uniform_constant": {"d_u": [0.0, 0.0], "d_v": [0.0, 0.0], "d_r": [0.0, 0.0]},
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

#: The defaults of each initial-state kind (``init=`` dicts), as for
#: :data:`DISTURBANCE_DEFAULTS`: ``fixed`` at rest at the origin with heading 0 (the paper's
#: start); ``random`` within 1 m of the reference's start, heading within pi/4 of its course,
#: surge in [0, 0.5] m/s (the kernel's default).
INIT_DEFAULTS: dict[str, dict[str, Any]] = {
    "fixed": {k: v for k, v in INIT_PRESETS["paper"].items() if k != "kind"},
    "random": {k: v for k, v in INIT_PRESETS["random"].items() if k != "kind"},
}

_SCALARS = ("tau_u_max_n", "tau_r_max_nm", "dt_s", "horizon_s", "lost_track_m")

def default_config() -> dict[str, Any]:
    """The default configuration (``auv_gym/Tracking-v0``) as a plain dict."""
    cfg: dict[str, Any] = _core.default_config()
    return cfg


def parse_autoreset_mode(mode: Any) -> AutoresetMode:
    """An ``autoreset_mode`` argument as Gymnasium's :class:`~gymnasium.vector.AutoresetMode`:
    the enum itself, or its name or value in any case (``"next_step"``, ``"NEXT_STEP"``,
    ``"NextStep"``, ``"nextstep"``; ``-`` for ``_`` too).

    Raises:
        ValueError: another string or object, naming the accepted ones.
    """
    if isinstance(mode, AutoresetMode):
        return mode
    if isinstance(mode, str):
        key = mode.strip().lower().replace("-", "_")
        for m in AutoresetMode:
            if key in (m.name.lower(), str(m.value).lower(), m.name.lower().replace("_", "")):
                return m
    raise ValueError(
        f"invalid autoreset_mode = {_brief(mode)}: expected an AutoresetMode or one of "
        f"{[m.name.lower() for m in AutoresetMode]} (names or values, any case)"
    )


def _named(presets: Mapping[str, Mapping[str, Any]], name: str, field: str) -> dict[str, Any]:
    if name not in presets:
        raise ValueError(f"invalid {field} = {_brief(name)}: expected one of {sorted(presets)} or a dict")
    return copy.deepcopy(dict(presets[name]))


def with_kind_defaults(value: Mapping[str, Any], defaults: Mapping[str, Mapping[str, Any]], field: str,
                   hint: str = "") -> dict[str, Any]:
    """``value`` (a dict with a ``kind``) over the defaults of its kind; a field the kind does
    not take raises ``ValueError``."""
    kind = value.get("kind")
    if not isinstance(kind, str):
        raise TypeError(f"{field} dict needs a string 'kind' (one of {list(defaults)}), got {_brief(kind)}")
    if kind not in defaults:
        raise ValueError(f"invalid {field}.kind = {_brief(kind)}: expected one of {list(defaults)}{hint}")
    fields = defaults[kind]
    extra = [k for k in value if k != "kind" and k not in fields]
    if extra:
        takes = f"takes {sorted(fields)}" if fields else "takes no other fields"
        raise ValueError(f"invalid {field}.{extra[0]}: not a field of kind {kind!r} ({field} of kind {kind!r} {takes})")
    return {"kind": kind, **copy.deepcopy(dict(fields)), **{k: v for k, v in value.items() if k != "kind"}}


def _family(spec: Mapping[str, Any], field: str, source: str) -> dict[str, Any]:
    """The ``family`` dict of a random source's ``spec`` (empty if left out), which takes no
    other key."""
    extra = sorted(set(spec) - {"source", "family"})
    if extra:
        raise ValueError(f"invalid {field}.{extra[0]}: a {source} trajectory takes only 'family'")
    family = spec.get("family", {})
    if not isinstance(family, Mapping):
        raise TypeError(f"{field}.family must be a dict, got {type(family).__name__}")
    return dict(family)


def _trajectory(spec: Any, field: str = "trajectory") -> dict[str, Any]:
    if isinstance(spec, str):
        if spec == "random":
            return {"source": "random", "family": default_family()}
        return {"source": "fixed", "trajectory": _named(TRAJECTORY_PRESETS, spec, field)}
    if not isinstance(spec, Mapping):
        raise TypeError(f"{field} must be a preset name or a dict, got {type(spec).__name__}")
    spec = dict(spec)
    if "source" in spec:
        source = spec["source"]
        if source == "random":
            return {"source": "random", "family": {**default_family(), **_family(spec, field, "random")}}
        if source == "random_circle":
            # the fields left out take the kernel's defaults
            return {"source": "random_circle", "family": _family(spec, field, "random_circle")}
        if source == "mixture":
            return {"source": "mixture", "members": _mixture_members(spec, field)}
        if source != "fixed":
            raise ValueError(f"invalid {field}.source = {_brief(source)}: expected 'fixed', 'random', "
                             f"'random_circle' or 'mixture'")
        extra = sorted(set(spec) - {"source", "trajectory"})
        if extra:
            raise ValueError(f"invalid {field}.{extra[0]}: a fixed trajectory takes only 'trajectory'")
        if "trajectory" not in spec:
            raise ValueError(f"missing {field}.trajectory: a fixed source needs a trajectory (a preset name "
                             f"of {sorted(TRAJECTORY_PRESETS)} or a dict with a 'kind')")
        return {"source": "fixed", "trajectory": _trajectory(spec["trajectory"], f"{field}.trajectory")["trajectory"]}
    return {"source": "fixed", "trajectory": with_kind_defaults(spec, TRAJECTORY_DEFAULTS, field)}


def _mixture_members(spec: Mapping[str, Any], field: str) -> list[dict[str, Any]]:
    """The members of a mixture source, each ``{"weight": ..., "spec": ...}`` with its spec
    normalised as a source of its own (a preset name, a dict with a ``kind``, or a source;
    the kernel refuses a member that is itself a mixture and checks the weights)."""
    extra = sorted(set(spec) - {"source", "members"})
    if extra:
        raise ValueError(f"invalid {field}.{extra[0]}: a mixture takes only 'members'")
    members = spec.get("members")
    if not isinstance(members, (list, tuple)):
        raise TypeError(f"{field}.members must be a list of {{'weight': ..., 'spec': ...}} dicts, "
                        f"got {type(members).__name__}")
    out = []
    for i, member in enumerate(members):
        at = f"{field}.members[{i}]"
        if not isinstance(member, Mapping):
            raise TypeError(f"{at} must be a dict {{'weight': ..., 'spec': ...}}, got {type(member).__name__}")
        extra = sorted(set(member) - {"weight", "spec"})
        if extra:
            raise ValueError(f"invalid {at}.{extra[0]}: a mixture member takes only 'weight' and 'spec'")
        missing = [k for k in ("weight", "spec") if k not in member]
        if missing:
            raise ValueError(f"missing {at}.{missing[0]}: a mixture member needs a 'weight' and a 'spec'")
        out.append({"weight": member["weight"], "spec": _trajectory(member["spec"], f"{at}.spec")})
    return out


def default_family() -> dict[str, Any]:
    """The random-trajectory family of ``RandomTracking-v0``."""
    fam: dict[str, Any] = _core.default_random_family()
    return fam


def _kind_dict(value: Any, presets: Mapping[str, Mapping[str, Any]], defaults: Mapping[str, Mapping[str, Any]],
               field: str, hint: str = "") -> dict[str, Any]:
    """A preset name, or a dict over the defaults of its ``kind``."""
    if isinstance(value, str):
        return _named(presets, value, field)
    if not isinstance(value, Mapping):
        raise TypeError(f"{field} must be a preset name or a dict, got {type(value).__name__}")
    return with_kind_defaults(value, defaults, field, hint)


def _params(value: Any, base: Mapping[str, Any]) -> dict[str, Any]:
    """A preset name, or a partial dict over ``base`` (the paper's parameters by default)."""
    if isinstance(value, str):
        return _named(PARAMS_PRESETS, value, "params")
    if not isinstance(value, Mapping):
        raise TypeError(f"params must be a preset name or a dict, got {type(value).__name__}")
    extra = [k for k in value if k not in PARAMS_PRESETS["paper"]]
    if extra:
        raise ValueError(f"invalid params.{extra[0]}: not a model parameter (expected some of "
                         f"{list(PARAMS_PRESETS['paper'])})")
    return {**dict(base), **dict(value)}


#: What each task version changes over the kernel's defaults (version 0). Version 1 (the
#: ``-v1`` ids): the extended observation (27 components: the reference in the body frame,
#: the course error, along/cross-track errors) and the reward's heading term on the hull's
#: heading rather than the course; with them PPO stops spinning the vehicle and tracks like
#: an underactuated vehicle (baselines/README.md, "Why v1"). Version 2 (the ``-v2`` ids):
#: version 1 with platform-independent, vectorised numerics (``numerics = "portable"``) for
#: the random reference, the random start and the randomisation: every transcendental that
#: affects a result comes from the kernel's own ``fastmath`` (or the ``libm`` crate) instead
#: of the platform's, and the random smooth reference is evaluated in vectorised chunks. The
#: randomisation is drawn in blocks over lanes on ``fastmath`` (rust/core/src/disturbances/lanes.rs)
#: and body velocities below 2^-450 are flushed to 0 after each step. The same task as
#: version 1; its rollouts differ in the last bits, and are the same bits on every platform.
#: Version 3 (the ``-v3`` ids, issue 17): version 2 with the integral observation
#: (``observation = "integral"``, 31 components: the extended one, then the integral of the
#: observed body-frame error with anti-windup and that error one step earlier,
#: :data:`auv_gym.INT_NAMES`), and a fine tracking term in the reward, ``w_fine exp(-|e| /
#: fine_scale_m)`` with 0.5 and 0.05 m, beside the broad one (1 m), so that the reward is no
#: longer flat near zero error (baselines/README.md, "Why v3"). The dynamics, distributions and
#: the first 27 components are version 2's. Version 4 (``auv_gym/RandomTrackingDR-v4``, issue
#: 16): version 3 with the counter-based random streams (``streams = "counter"``): the
#: randomisation's within-episode variates (Gauss-Markov and current innovations, switches,
#: observation noise) come from the ChaCha8 block function keyed per episode and evaluated at
#: the episode's step counter, computed for a chunk's envs together, instead of two buffered
#: per-env streams (rust/core/src/rng.rs). The same task and distributions as version 3, with
#: 32-bit uniforms; other draws. Where nothing is drawn within an episode (no process, no
#: noise: every other registered task) version 4 is version 3 bit for bit, so only the DR id
#: has a ``-v4``. Version 5 (``auv_gym/RandomTrackingDR-v5``, issue 16): version 4 with the
#: single-precision normals (``normals = "single"``): each within-episode normal of the
#: randomisation (the Gauss-Markov processes' stationary starts and innovations, the slowly
#: varying current's, the observation noise) is a Box-Muller pair computed in ``f32``
#: (``auv_core::fastmath::box_muller32``) from the two 32-bit words of the slots version 4 reads
#: for that pair, the same pairs in the same order, and cheaper than version 4's
#: double-precision pair. Each value is within ``2e-7 (1 + |z|)`` of the exact pair of its own
#: uniforms and at most 6.56 in magnitude (6.66 before). Its uniforms are version 4's to 31 and
#: 24 bits, so its normals are version 4's to within 1e-6 (1e-4 at the smallest radii), not bit
#: for bit: the same distributions, other results. The episode settings drawn at reset are
#: version 4's bit for bit; where no normal is drawn within an episode version 5 is version 4 bit for
#: bit, so only the DR id has a ``-v5``.
TASK_VERSIONS: dict[int, dict[str, Any]] = {
    0: {},
    1: {"observation": "extended", "reward": {"heading": "body"}},
    2: {"observation": "extended", "reward": {"heading": "body"}, "numerics": "portable"},
    3: {"observation": "integral", "reward": {"heading": "body", "w_fine": 0.5, "fine_scale_m": 0.05},
        "numerics": "portable"},
    4: {"observation": "integral", "reward": {"heading": "body", "w_fine": 0.5, "fine_scale_m": 0.05},
        "numerics": "portable", "streams": "counter"},
    5: {"observation": "integral", "reward": {"heading": "body", "w_fine": 0.5, "fine_scale_m": 0.05},
        "numerics": "portable", "streams": "counter", "normals": "single"},
}


def merge_config(base: Mapping[str, Any] | None = None, **kwargs: Any) -> dict[str, Any]:
    """The configuration dict for keyword arguments, merged over ``base`` (default:
    :func:`default_config`), not yet validated: :func:`build_config` and the envs' kernels
    validate it, once, in Rust.

    Keyword arguments: ``trajectory`` (preset name or dict), ``disturbance`` (``"none"``,
    ``"paper"``, ``"random"`` or dict), ``params`` (``"paper"``, ``"prestero"`` or a partial
    dict), ``init`` (``"paper"``, ``"random"`` or dict), ``reward`` and ``envelope`` (partial
    dicts), ``randomization`` (a preset name of :data:`auv_gym.randomization.PRESETS`, a
    ``.json``/``.toml`` path, or a dict whose fields replace the base's; see
    :mod:`auv_gym.randomization`), ``observation`` (``"base"``: 17 components,
    ``"extended"``: 27, or ``"integral"``: 31), ``numerics`` (``"legacy"`` or ``"portable"``: the numerics of the random
    reference, start and randomisation; task version 2 sets ``"portable"``), ``streams``
    (``"per_env"`` or ``"counter"``: where the randomisation's within-episode variates come
    from; task version 4 sets ``"counter"``, which needs ``"portable"``), ``normals``
    (``"double"`` or ``"single"``: the precision of the Box-Muller normals drawn within an
    episode; task version 5 sets ``"single"``, which needs ``"counter"``), ``task_version``
    (0 to 5, applied first: :data:`TASK_VERSIONS`), and
    the scalars ``tau_u_max_n``, ``tau_r_max_nm``, ``dt_s``, ``substeps``,
    ``horizon_s``, ``lost_track_m``.

    Raises:
        TypeError: an unknown keyword, or a keyword of the wrong type (the configuration's own
            fields are checked by the kernel).
        ValueError: an unknown preset, kind or field of a kind.
    """
    cfg = copy.deepcopy(dict(base)) if base is not None else default_config()
    version = as_int(kwargs.pop("task_version", 0), "task_version")
    if version not in TASK_VERSIONS:
        raise ValueError(f"invalid task_version = {version}: must be one of {sorted(TASK_VERSIONS)}")
    for key, value in TASK_VERSIONS[version].items():
        cfg[key] = {**cfg[key], **value} if isinstance(value, Mapping) else value
    for key, value in kwargs.items():
        if key == "trajectory":
            cfg["trajectory"] = _trajectory(value)
        elif key == "disturbance":
            cfg["disturbance"] = _kind_dict(value, DISTURBANCE_PRESETS, DISTURBANCE_DEFAULTS, "disturbance",
                                            " (the time-varying kinds go in randomization.accel)")
        elif key == "init":
            if isinstance(value, Mapping) and "kind" not in value:
                # no kind: the fields replace those of the base's start
                value = {**cfg["init"], **dict(value)}
            cfg["init"] = _kind_dict(value, INIT_PRESETS, INIT_DEFAULTS, "init")
        elif key == "params":
            cfg["params"] = _params(value, cfg["params"])
        elif key == "observation":
            if not isinstance(value, str):
                raise TypeError(
                    f"observation must be a string ('base', 'extended' or 'integral'), got {type(value).__name__}"
                )
            if value not in ("base", "extended", "integral"):
                raise ValueError(
                    f"invalid observation = {_brief(value)}: expected 'base' (17 components), 'extended' (27) "
                    "or 'integral' (31)"
                )
            cfg["observation"] = value
        elif key == "randomization":
            cfg["randomization"] = resolve(value, cfg.get("randomization"))
        elif key in ("reward", "envelope"):
            if not isinstance(value, Mapping):
                raise TypeError(f"{key} must be a dict, got {type(value).__name__}")
            cfg[key] = {**cfg[key], **dict(value)}
            heading = cfg[key].get("heading", "course") if key == "reward" else "course"
            if isinstance(heading, str) and heading not in ("course", "body"):
                raise ValueError(f"invalid reward.heading = {_brief(heading)}: expected 'course' or 'body'")
        elif key in ("tau_u_max_n", "tau_r_max_nm"):
            cfg["limits"][key] = as_real(value, key)
        elif key == "substeps":
            cfg["substeps"] = as_int(value, "substeps")
            if not 0 <= cfg["substeps"] <= _U32_MAX:  # the kernel's own check covers [1, 1000]
                raise ValueError(f"invalid substeps = {fmt_num(value)}: must be an integer in [1, 1000]")
        elif key in ("numerics", "streams", "normals"):
            if not isinstance(value, str):
                names = " or ".join(f"'{n}'" for n in _NAME_FIELDS[key] or ())
                raise TypeError(f"{key} must be a string ({names}), got {type(value).__name__}")
            cfg[key] = value  # the kernel checks the name
        elif key in _SCALARS:
            cfg[key] = as_real(value, key)
        else:
            raise TypeError(f"unexpected keyword argument {_brief(key)}")
    return cfg


def check_config(config: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``config`` validated by the kernel (one crossing into Rust, typed), returned normalised
    (every field, defaults filled in) with the values derived from it: ``max_steps``,
    ``obs_dim``, ``obs_bounds``, ``reward_bounds``, ``render_fps``, ``dt_s``.

    Raises:
        TypeError: a value of the wrong type, naming its dotted path (``bool`` is no number,
            ``1.0`` no integer).
        ValueError: a value outside its allowed range, NaN or infinite, naming the dotted
            path, the value and the allowed range.
    """
    return _core.check_config(config)


def build_config(base: Mapping[str, Any] | None = None, **kwargs: Any) -> dict[str, Any]:
    """The full, validated configuration dict for keyword arguments (see
    :func:`merge_config`), merged over ``base`` (default: :func:`default_config`).

    Raises:
        TypeError: an unknown keyword or a value of the wrong type.
        ValueError: a value outside its allowed range (the message names the field's dotted
            path, the value and the allowed range).
    """
    return check_config(merge_config(base, **kwargs))[0]
