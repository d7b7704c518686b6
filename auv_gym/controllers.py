"""Baseline policies: the paper's NFTSM controller and its NTSMC baseline, as SB3 predictors.

Both act from the observation the agent sees (``auv_gym.OBS_NAMES``), plus their own memory
(the surge integral ``u~_e`` of the NFTSM surface), at the env's control period and within the env's
actuator limits; the control law runs in Rust (``auv_core::control``, one call per batch).
The controller's internal model is always the paper's nominal vehicle, never the
simulated plant, so parameter randomisation is a genuine model error for them.

>>> import gymnasium as gym, auv_gym
>>> from auv_gym.controllers import NFTSM
>>> env = gym.make("auv_gym/Tracking-v0")
>>> policy = NFTSM(env)                      # tuned gains, limits and dt_s read from env
>>> obs, _ = env.reset(seed=0)
>>> action, _ = policy.predict(obs, episode_start=True)
>>> action.shape, action.dtype.name
((2,), 'float32')

**NTSMC reading.** The paper's baseline, the NTSMC of its ref. [21], is not printed
in the paper. It is read here as the same surfaces and laws without the fast terms,
``alpha1 = alpha2 = 0``; every other parameter is settable, so other readings of [21] can be
configured through ``gains={...}``.

**Gains.** ``gains="tuned"`` (default): the sets found by ``baselines/tune_controllers.py``
for the default benchmark setting (``dt_s = 0.05``, 80 N, 50 N m) on training scenarios of
``auv_gym/RandomTracking-v0`` (training seeds 0-255, validation seeds 5000-5511; evaluation
seeds are >= 10000), shipped in ``auv_gym/data/tuned_gains.json``. The tuned presets are
versioned (:data:`TUNED_VERSION`): ``"tuned"`` is the newest, ``"tuned_v2"`` names it
explicitly, and the older versions stay available (``"tuned_v1"``: the sets of auv-gym 0.1.0,
``auv_gym/data/tuned_gains_v1.json``). ``"paper_case1"`` (lines,
case 3) and ``"paper_case2"`` (circles) are the paper's sets (with ``k = l = 10``, which the
paper does not give); ``"paper"`` is ``"paper_case1"``. For NTSMC the paper sets get
``alpha1 = alpha2 = 0``. A dict overrides any :data:`PARAM_FIELDS` of ``"paper_case1"`` (a
fixed base, unlike the re-tunable set).
At the benchmark's 20 Hz control period the paper's gains (boundary layer ``phi = 0.01`` with
``k = 10``) chatter between the actuator limits (see the paper-reproduction page of the documentation).
"""

from __future__ import annotations

import json
import numbers
from collections.abc import Mapping
from functools import cache
from importlib import resources
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from auv_gym import _core
from auv_gym.config import (
    TRAJECTORY_DEFAULTS,
    TRAJECTORY_PRESETS,
    as_int,
    as_real,
    default_config,
    with_kind_defaults,
)

if TYPE_CHECKING:
    from typing import Self

__all__ = [
    "GAIN_SETS",
    "NFTSM",
    "NTSMC",
    "PARAM_FIELDS",
    "TUNED_VERSION",
    "TUNED_VERSIONS",
    "SlidingModeController",
    "controller_params",
    "convergence_time",
    "simulate",
    "tuned_gains",
]

#: Fields of the controller parameters (``auv_core::control::ControllerParams``).
PARAM_FIELDS: tuple[str, ...] = (
    "g_x", "g_y", "h_x", "h_y", "alpha1", "alpha2", "beta1", "beta2", "gamma1", "gamma2",
    "k1", "k2", "l1", "l2", "phi", "ue_int0", "den_min",
)

#: The version of the tuned presets that ``gains="tuned"`` means (a new tuning that moves the
#: gains is a new version; see the changelog).
TUNED_VERSION = 2

#: Every version of the tuned presets still shipped (``gains="tuned_v<N>"``).
TUNED_VERSIONS: tuple[int, ...] = (1, 2)

#: Named gain sets accepted by ``gains=``.
GAIN_SETS: tuple[str, ...] = ("tuned", *(f"tuned_v{v}" for v in TUNED_VERSIONS), "paper", "paper_case1",
                              "paper_case2")

_KINDS = ("nftsm", "ntsmc")
_OBS_DIM = int(_core.OBS_DIM)
_CONTEXT_DIM = int(_core.CONTEXT_DIM)
_EXT_DIM = len(_core.EXT_NAMES)
_INT_DIM = len(_core.INT_NAMES)


@cache
def _tuned_file(version: int) -> str:
    # the newest version is tuned_gains.json; an older one keeps its numbered file
    name = "tuned_gains.json" if version == TUNED_VERSION else f"tuned_gains_v{version}.json"
    return resources.files("auv_gym").joinpath("data", name).read_text(encoding="utf-8")


def tuned_gains(version: int | None = None) -> dict[str, Any]:
    """The shipped tuned gain sets of ``version`` (default :data:`TUNED_VERSION`; one of
    :data:`TUNED_VERSIONS`) with their provenance (``auv_gym/data/tuned_gains.json``, older
    versions ``tuned_gains_v<N>.json``): keys ``nftsm`` and ``ntsmc`` hold the parameters,
    ``setting``, ``objective``, ``search`` and ``command`` say how they were found.

    Raises:
        ValueError: a version that is not shipped.
    """
    v = TUNED_VERSION if version is None else version
    if isinstance(v, bool) or v not in TUNED_VERSIONS:
        raise ValueError(f"invalid tuned-preset version = {version!r}: expected one of {TUNED_VERSIONS}")
    data: dict[str, Any] = json.loads(_tuned_file(v))
    return data


def controller_params(kind: str, gains: str | Mapping[str, float] = "tuned") -> dict[str, float]:
    """The full, validated parameter dict of controller ``kind`` (``"nftsm"`` or ``"ntsmc"``)
    for a named gain set (:data:`GAIN_SETS`) or a dict overriding fields of ``"paper_case1"``
    (for ``"ntsmc"``: of its ``alpha1 = alpha2 = 0`` version; a given ``alpha`` wins).

    Raises:
        ValueError: unknown kind, set name or field, or a value outside its range (the
            message names the field).
        TypeError: a value that is not a real number.
    """
    if kind not in _KINDS:
        raise ValueError(f"invalid kind = {kind!r}: expected one of {_KINDS}")
    if isinstance(gains, str):
        if gains == "tuned" or (gains.startswith("tuned_v") and gains in GAIN_SETS):
            version = TUNED_VERSION if gains == "tuned" else int(gains.removeprefix("tuned_v"))
            params = dict(tuned_gains(version)[kind]["params"])
        elif gains in ("paper", "paper_case1", "paper_case2"):
            name = "paper_case1" if gains == "paper" else gains
            params = _core.controller_preset(name, kind == "ntsmc")
        else:
            raise ValueError(f"invalid gains = {gains!r}: expected one of {GAIN_SETS} or a dict")
    elif isinstance(gains, Mapping):
        unknown = sorted(set(gains) - set(PARAM_FIELDS))
        if unknown:
            raise ValueError(f"unknown controller parameters {unknown}; allowed: {list(PARAM_FIELDS)}")
        for k, v in gains.items():
            if not isinstance(v, numbers.Real) or isinstance(v, bool | np.bool_):
                raise TypeError(f"gains[{k!r}] must be a real number, got {type(v).__name__} {v!r}")
        given = {k: as_real(v, f"controller.{k}") for k, v in gains.items()}
        base = _core.controller_preset("paper_case1", kind == "ntsmc")
        params = {**base, **given}
    else:
        raise TypeError(f"gains must be a set name or a dict, got {type(gains).__name__}")
    out: dict[str, float] = _core.check_controller_params(params, "controller")
    return out


def _number(name: str, value: Any) -> float:
    return as_real(value, name)


class SlidingModeController:
    """Shared implementation of :class:`NFTSM` and :class:`NTSMC` (SB3 predictor protocol).

    Args:
        env: an ``auv_gym`` env (or a wrapper of one), a native vector env, the SB3 adapter, or
            a vector env of ``auv_gym`` envs (gymnasium's ``SyncVectorEnv``, SB3's
            ``DummyVecEnv``, ``VecNormalize`` over any of them: read through
            ``get_attr("config")``). Its configuration supplies the documented constants
            ``limits.tau_u_max_n``, ``limits.tau_r_max_nm`` and ``dt_s``; nothing else of the env
            is read. Without an env, the default benchmark setting.
        gains: ``"tuned"`` (default; the newest tuned presets), ``"tuned_v1"``/``"tuned_v2"``,
            ``"paper"``/``"paper_case1"``, ``"paper_case2"``, or a
            dict overriding fields of ``"paper_case1"`` (:func:`controller_params`).
        tau_u_max_n, tau_r_max_nm, dt_s: explicit values; they take precedence over the env's.

    The raw command of the control law is saturated to the limits and scaled into the action
    space ``[-1, 1]^2``; :attr:`saturated_fraction` reports how often it had to be clipped.

    **VecNormalize.** The control law needs raw observations. Built on a ``VecNormalize``
    with ``norm_obs=True``, the controller accepts that env's observations as
    ``evaluate_policy(controller, venv)`` passes them: a normalised observation is replaced by
    the raw one of the same step (``venv.get_original_obs()``, exact, unlike un-normalising),
    after checking that it is the normalised form of it; an observation that is neither the
    raw nor the normalised last one raises ``ValueError``. ``evaluate_policy`` reads the returns
    from ``info["episode"]`` (the adapter's or ``Monitor``'s), i.e. the raw rewards.

    **Memory.** One memory per row of the observation batch; ``episode_start[i]`` true resets
    row ``i`` before acting (as SB3's ``evaluate_policy`` passes it: all true on the first
    call, then the ``done`` flags). Without ``episode_start``, call :meth:`reset` between
    episodes. A batch of a different size than the previous call starts fresh memories for
    all rows.
    """

    kind: ClassVar[str] = ""

    def __init__(
        self,
        env: Any = None,
        *,
        gains: str | Mapping[str, float] = "tuned",
        tau_u_max_n: float | None = None,
        tau_r_max_nm: float | None = None,
        dt_s: float | None = None,
    ) -> None:
        if self.kind not in _KINDS:
            raise TypeError("use NFTSM or NTSMC, not the base class")
        cfg = _env_config(env) if env is not None else default_config()
        #: the VecNormalize (norm_obs) the controller was built on, whose observations it
        #: maps back to the raw ones (see the class docstring)
        self._normalizer: Any = _obs_normalizer(env)
        lim = cfg["limits"]
        self.tau_u_max_n: float = _number("tau_u_max_n", lim["tau_u_max_n"] if tau_u_max_n is None else tau_u_max_n)
        self.tau_r_max_nm: float = _number(
            "tau_r_max_nm", lim["tau_r_max_nm"] if tau_r_max_nm is None else tau_r_max_nm
        )
        self.dt_s: float = _number("dt_s", cfg["dt_s"] if dt_s is None else dt_s)
        self.gains: str | dict[str, float] = gains if isinstance(gains, str) else dict(gains)
        #: The full parameter set in use (the symbols of the model page).
        self.params: dict[str, float] = controller_params(self.kind, gains)
        self._ctrl = _core.Controller(self.params, None, self.tau_u_max_n, self.tau_r_max_nm, self.dt_s, 1)

    @classmethod
    def from_config(cls, config: Mapping[str, Any], *, gains: str | Mapping[str, float] = "tuned") -> Self:
        """The controller for an env configuration dict (``env.unwrapped.config`` or
        :func:`auv_gym.config.build_config`'s output): its ``limits`` and ``dt_s`` are used."""
        if not isinstance(config, Mapping) or "limits" not in config or "dt_s" not in config:
            raise TypeError("config must be an auv_gym configuration dict with 'limits' and 'dt_s'")
        lim = config["limits"]
        return cls(gains=gains, tau_u_max_n=lim["tau_u_max_n"], tau_r_max_nm=lim["tau_r_max_nm"],
                   dt_s=config["dt_s"])

    # --- SB3 predictor protocol ----------------------------------------------------------

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """Actions for one observation ``(17,)`` (returns ``(2,)``) or a batch ``(n, 17)``
        (returns ``(n, 2)``), float32 in ``[-1, 1]``. ``state`` is unused (the memory lives
        in the controller) and ``None`` is returned in its place; ``deterministic`` is
        accepted for SB3 compatibility (the laws are deterministic).

        Raises:
            TypeError: a non-numeric observation or a dict observation.
            ValueError: a wrong shape or a NaN/inf observation.
        """
        if isinstance(observation, Mapping):
            raise TypeError("dict observations are not supported: pass the env's (17,) or (n, 17) array")
        obs = np.asarray(observation)
        if obs.dtype.kind not in "fiu" or obs.dtype.kind == "b":
            raise TypeError(f"observation must hold real numbers, got dtype {obs.dtype}")
        if self._normalizer is not None:
            obs = self._raw_observation(obs)
        single = obs.ndim == 1
        if single:
            obs = obs.reshape(1, -1)
        widths = tuple(_OBS_DIM + extra + ctx
                       for extra in (0, _EXT_DIM, _EXT_DIM + _INT_DIM) for ctx in (0, _CONTEXT_DIM))
        if obs.ndim != 2 or obs.shape[1] not in widths:
            raise ValueError(
                f"observation has shape {np.shape(observation)}, expected ({_OBS_DIM},) or (n, {_OBS_DIM}) "
                f"(or {widths[1:]} columns: the extended or integral observation and/or the randomisation context)"
            )
        # the controllers need the first 17 components (and keep the nominal model: no context)
        obs = obs[:, :_OBS_DIM]
        n = obs.shape[0]
        if n < 1:
            raise ValueError("observation batch is empty")
        obs32 = np.ascontiguousarray(obs, dtype=np.float32)
        if n != self._ctrl.num_envs:
            self._ctrl.resize(n)
        start = None
        if episode_start is not None:
            es = np.asarray(episode_start)
            if es.size != n:
                raise ValueError(f"episode_start has {es.size} entries, expected {n} (one per observation row)")
            start = np.ascontiguousarray(es.reshape(n), dtype=np.bool_)
        actions = self._ctrl.predict(obs32, start)
        return (actions[0] if single else actions), None

    def _raw_observation(self, obs: NDArray[Any]) -> NDArray[Any]:
        """The raw observation behind ``obs`` when the controller was built on a
        ``VecNormalize`` with ``norm_obs``: ``obs`` itself if it is the raw one, else the raw
        observation of the VecNormalize's last reset/step if ``obs`` is its normalised form."""
        vn = self._normalizer
        raw = np.asarray(vn.get_original_obs())
        if obs.shape == raw.shape:
            if np.array_equal(obs, raw):
                return obs
            if np.array_equal(obs, vn.normalize_obs(raw)):
                out: NDArray[Any] = raw
                return out
        elif obs.ndim == 1 and raw.ndim == 2 and raw.shape[0] == 1 and obs.shape == raw.shape[1:]:
            if np.array_equal(obs, raw[0]):
                return obs
            if np.array_equal(obs, vn.normalize_obs(raw)[0]):
                row: NDArray[Any] = raw[0]
                return row
        raise ValueError(
            f"{type(self).__name__} was built on a VecNormalize with norm_obs=True and got an observation that is "
            "neither the raw nor the normalised form of that VecNormalize's last observation; the control law "
            "needs raw observations: pass VecNormalize.get_original_obs(), or build the controller on the "
            "unnormalised env"
        )

    # --- memory and diagnostics ----------------------------------------------------------

    def reset(self, mask: Any = None) -> None:
        """Fresh memory for the rows where ``mask`` is true (all rows for ``None``)."""
        if mask is None:
            self._ctrl.reset(None)
            return
        m = np.asarray(mask)
        if m.size != self._ctrl.num_envs:
            raise ValueError(f"mask has {m.size} entries, expected {self._ctrl.num_envs}")
        self._ctrl.reset(np.ascontiguousarray(m.reshape(-1), dtype=np.bool_))

    @property
    def num_envs(self) -> int:
        """Number of memories (rows of the last batch)."""
        return int(self._ctrl.num_envs)

    @property
    def stats(self) -> dict[str, int]:
        """Counters since construction or :meth:`reset_stats`, summed over rows: ``steps``
        (decisions), ``saturated_u``, ``saturated_r``, ``saturated_any`` (decisions whose raw
        command was clipped to the limits) and ``guard`` (the ``tau_r`` denominator guard
        engaged)."""
        return dict(self._ctrl.stats())

    @property
    def saturated_fraction(self) -> float:
        """Fraction of decisions with at least one channel clipped to its limit (0 before the
        first decision)."""
        s = self._ctrl.stats()
        return s["saturated_any"] / s["steps"] if s["steps"] else 0.0

    def reset_stats(self) -> None:
        """Sets the counters to zero."""
        self._ctrl.reset_stats()

    def __repr__(self) -> str:
        g = self.gains if isinstance(self.gains, str) else "custom"
        return (f"{type(self).__name__}(gains={g!r}, tau_u_max_n={self.tau_u_max_n}, "
                f"tau_r_max_nm={self.tau_r_max_nm}, dt_s={self.dt_s})")


class NFTSM(SlidingModeController):
    """The paper's nonsingular fast terminal sliding-mode controller (Wang & Du 2024,
    Theorem 3) with the DVTER desired velocities (Theorem 2), as an SB3 predictor. See
    :class:`SlidingModeController` for the arguments."""

    kind: ClassVar[str] = "nftsm"


class NTSMC(SlidingModeController):
    """The baseline NTSMC (the paper's ref. [21]) as read here: NFTSM without the
    fast terms, ``alpha1 = alpha2 = 0``. See :class:`SlidingModeController`."""

    kind: ClassVar[str] = "ntsmc"


def _is_config(cfg: Any) -> bool:
    return isinstance(cfg, Mapping) and "limits" in cfg and "dt_s" in cfg


def _env_config(env: Any) -> dict[str, Any]:
    """The auv_gym configuration behind ``env``: an auv_gym env or a wrapper of one, a native
    vector env or the SB3 adapter, or a vector env of auv_gym envs whose ``get_attr("config")``
    answers (gymnasium's ``SyncVectorEnv``, SB3's ``DummyVecEnv``/``SubprocVecEnv`` and wrappers
    such as ``VecNormalize``); every sub-env must have the same limits and ``dt_s``."""
    raw = getattr(env, "unwrapped", env)
    cfg = getattr(raw, "config", None)
    if isinstance(cfg, Mapping) and _is_config(cfg):
        return dict(cfg)
    get_attr = getattr(env, "get_attr", None)
    cfgs: Any = None
    if callable(get_attr):
        try:
            cfgs = list(get_attr("config"))
        except (AttributeError, TypeError):  # sub-envs that are not auv_gym envs
            cfgs = None
    if not cfgs or not all(_is_config(c) for c in cfgs):
        raise TypeError(
            "env must be an auv_gym env (with .unwrapped.config holding 'limits' and 'dt_s') or a vector env of "
            f"them (get_attr('config')), got {type(env).__name__}"
        )
    first = cfgs[0]
    for i, c in enumerate(cfgs):
        for key in ("tau_u_max_n", "tau_r_max_nm"):
            if c["limits"][key] != first["limits"][key]:
                raise ValueError(f"the sub-envs differ in limits.{key} (env 0: {first['limits'][key]}, "
                                 f"env {i}: {c['limits'][key]}): one controller needs one setting")
        if c["dt_s"] != first["dt_s"]:
            raise ValueError(f"the sub-envs differ in dt_s (env 0: {first['dt_s']}, env {i}: {c['dt_s']})")
    return dict(first)


def _obs_normalizer(env: Any) -> Any:
    """The ``VecNormalize`` with ``norm_obs`` in ``env``'s wrapper chain, or ``None``."""
    while env is not None:
        if type(env).__name__ == "VecNormalize" and getattr(env, "norm_obs", False):
            return env
        env = getattr(env, "venv", None)
    return None


# --- continuous-time closed loop (SPEC §6 protocol) ----------------------------------------


def simulate(
    kind: str = "nftsm",
    gains: str | Mapping[str, float] = "paper_case1",
    trajectory: str | Mapping[str, Any] = "paper_line",
    *,
    disturbance: tuple[float, float, float] = (0.0, 0.0, 0.0),
    init: tuple[float, ...] | list[float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    dt_s: float = 1e-3,
    horizon_s: float = 20.0,
    limits: tuple[float, float] | None = None,
    record_every: int = 1,
) -> dict[str, Any]:
    """Closed loop with the paper's simulation protocol: the law is evaluated at every RK4 step of
    ``dt_s`` [s] on the paper's nominal model, driving the paper's plant along
    ``trajectory`` (a name of :data:`auv_gym.config.TRAJECTORY_PRESETS` or a trajectory dict,
    whose missing fields come from :data:`auv_gym.config.TRAJECTORY_DEFAULTS`)
    from ``init = [x, y, psi, u, v, r]`` with disturbance accelerations ``(d_u, d_v, d_r)``;
    no actuator limits unless ``limits = (tau_u_max_n, tau_r_max_nm)``.

    Returns a dict of float64 arrays ``t, x, y, psi, u, v, r, x_d, y_d, x_e, y_e, u_e, v_e,
    tau_u, tau_r, s1, s2, u_d, v_d, ve_dot, ue_int, den`` (sample ``i`` at ``t[i]``, command
    applied over the next step) and ``guard_count`` (int, steps with the denominator guard on).

    Runs in Rust with the GIL released; Ctrl-C stops it within about 20 ms
    (``KeyboardInterrupt``). At most ``1e8`` steps and ``1e7`` recorded samples
    (``horizon_s / dt_s / record_every``): more is a ``ValueError`` naming the size, raised
    before any step, as is a ``MemoryError`` when the trace does not fit in memory.
    """
    params = controller_params(kind, gains)
    if isinstance(trajectory, str):
        if trajectory not in TRAJECTORY_PRESETS:
            raise ValueError(f"invalid trajectory = {trajectory!r}: expected one of {sorted(TRAJECTORY_PRESETS)}")
        traj: Mapping[str, Any] = TRAJECTORY_PRESETS[trajectory]
    elif isinstance(trajectory, Mapping):
        traj = with_kind_defaults(trajectory, TRAJECTORY_DEFAULTS, "trajectory")
    else:
        raise TypeError(f"trajectory must be a preset name or a dict, got {type(trajectory).__name__}")
    d = tuple(_number("disturbance", x) for x in disturbance)
    s0 = [_number("init", x) for x in init]
    if len(d) != 3:
        raise ValueError(f"disturbance must be (d_u, d_v, d_r), got {len(d)} values")
    if len(s0) != 6:
        raise ValueError(f"init must be [x, y, psi, u, v, r], got {len(s0)} values")
    lim = None if limits is None else (_number("limits", limits[0]), _number("limits", limits[1]))
    every = as_int(record_every, "record_every", 1, 2**63 - 1)
    out: dict[str, Any] = _core.simulate_closed_loop(
        params, dict(traj),
        disturbance=(d[0], d[1], d[2]), init=s0, dt_s=_number("dt_s", dt_s),
        horizon_s=_number("horizon_s", horizon_s), limits=lim, record_every=every,
    )
    return out


def convergence_time(t: Any, e: Any, eps: float) -> float | None:
    """The first time after which ``|e| < eps`` for the rest of the record
    (interpolated between samples), ``None`` if ``e`` has not settled by the last sample."""
    return _core.convergence_time(
        np.ascontiguousarray(t, dtype=np.float64), np.ascontiguousarray(e, dtype=np.float64), float(eps)
    )
