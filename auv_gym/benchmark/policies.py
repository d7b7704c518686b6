"""Policies the benchmark can score, behind one batched interface.

A policy is *built* per scenario from the scenario's validated configuration (so controllers
see the documented constants: limits, control period) and then *acts* on a batch of
observations ``(n, d)``, returning normalised actions ``(n, 2)``: ``d`` is the policy's
``obs_dim`` attribute if it has one (an SB3 model's observation space: 17 for agents trained on
the ``-v0`` ids, 27 for ``-v1``), else 17. The benchmark's kernel produces the extended
observation, whose first 17 components are the ``-v0`` observation. ``episode_start`` marks the
rows whose episode has just begun (all of them at the first step).

Policy specs accepted by :func:`load_policy` and ``auv-gym bench --policy``:

- ``nftsm``, ``ntsmc``: the built-in baselines with the tuned gains; ``nftsm-paper``,
  ``ntsmc-paper``: with the paper's gains;
- ``zero``: zero action; ``random``: uniform random actions (seeded per scenario);
- the name of a shipped reference agent (``ppo_v1_seed0``, ...: :func:`auv_gym.agents.names`);
- a path to a stable-baselines3 ``.zip`` (PPO, SAC, TD3 or A2C; the algorithm from the run's
  ``run.json``, see :func:`sb3_algorithm`), with ``vecnormalize.pkl`` beside it (or a
  checkpoint's own statistics, :func:`vecnormalize_path`) applied to the observations if
  present. Both files are pickled: loading them runs the code they contain, so only load files
  you trust. The network acts through :func:`portable_network` (double precision, a fixed order
  of operations: the same actions on every CPU) where the suite asks for it (``agent_inference``
  of :class:`~auv_gym.benchmark.Scenario`, suite ``v2``) and its policy is one it covers, else
  through torch (see :data:`~auv_gym.benchmark.policies.INFERENCE`);
- ``module:attribute``: a Python callable ``f(obs_batch) -> action_batch`` or an object with
  SB3's ``predict(observation, state=None, episode_start=None, deterministic=True)``.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import pickle
import re
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from auv_gym._core import Mlp

__all__ = [
    "INFERENCE",
    "SB3_ALGOS",
    "BuiltPolicy",
    "PolicySpec",
    "load_policy",
    "portable_network",
    "run_record",
    "sb3_algorithm",
    "sb3_policy_builder",
    "sb3_policy_spec",
    "vecnormalize_path",
]

Obs = NDArray[np.float32]
Act = NDArray[np.float32]


class BuiltPolicy(Protocol):
    """A policy bound to one scenario configuration."""

    def act(self, obs: Obs, episode_start: NDArray[np.bool_]) -> Act: ...


#: ``"portable"`` and ``"torch"``, the ways a learned agent's network may be evaluated (the
#: values of :attr:`Scenario.agent_inference <auv_gym.benchmark.Scenario.agent_inference>`).
#: ``"portable"`` is :func:`portable_network`, double precision with each sum in a fixed order
#: and no fused multiply-add, the same bits on every machine. ``"torch"`` is the model's own
#: ``predict``, torch's float32 kernels, whose rounding depends on the CPU's instruction set, so
#: scores agree across machines to about 1e-4 only.
INFERENCE: tuple[str, ...] = ("portable", "torch")


class PolicySpec:
    """A named policy and how to build it for a scenario.

    ``build(config, seed)`` makes the policy; with ``inference_aware``, ``build(config, seed,
    inference)`` also takes how a learned network is evaluated (one of
    :data:`~auv_gym.benchmark.policies.INFERENCE`).
    """

    def __init__(self, name: str, build: Callable[..., BuiltPolicy], kind: str, *,
                 inference_aware: bool = False, rows_independent: Callable[[str], bool] | None = None) -> None:
        self.name = name
        self.kind = kind
        self._build = build
        self._inference_aware = inference_aware
        self._rows_independent = rows_independent

    def rows_independent(self, inference: str = "portable") -> bool:
        """True when the policy built for ``inference`` acts on each row alone, so that its
        action for an episode does not depend on the other episodes of the batch, and a run
        splits into chunks of episodes with the same numbers (the Ray backend,
        :mod:`auv_gym.distributed.chunks`): the built-in controllers (``kind == "baseline"``),
        and a learned agent whose network the portable inference covers, under
        ``inference="portable"`` (:func:`~auv_gym.benchmark.policies.portable_network`; row by row it gives the batch's
        bits). Not a batched torch network, whose float32 result may depend on the batch
        size, nor a Python policy, which may keep state across rows."""
        if self.kind == "baseline":
            return True
        return self._rows_independent is not None and bool(self._rows_independent(inference))

    def build(self, config: dict[str, Any], seed: int, inference: str = "portable") -> BuiltPolicy:
        """The policy for a scenario with validated ``config``; ``seed`` seeds any randomness;
        ``inference`` (one of :data:`~auv_gym.benchmark.policies.INFERENCE`) is how a learned
        agent's network is evaluated, the scenario's
        :attr:`~auv_gym.benchmark.Scenario.agent_inference` (other policies ignore it).

        Raises:
            ValueError: ``inference`` is not one of :data:`~auv_gym.benchmark.policies.INFERENCE`.
        """
        if inference not in INFERENCE:
            raise ValueError(f"inference: {inference!r} is not one of {', '.join(map(repr, INFERENCE))}")
        if self._inference_aware:
            return self._build(config, seed, inference)
        return self._build(config, seed)

    def __repr__(self) -> str:
        return f"PolicySpec({self.name!r}, kind={self.kind!r})"


class _Zero:
    def act(self, obs: Obs, episode_start: NDArray[np.bool_]) -> Act:
        return np.zeros((obs.shape[0], 2), dtype=np.float32)


class _Random:
    def __init__(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, obs: Obs, episode_start: NDArray[np.bool_]) -> Act:
        return self._rng.uniform(-1.0, 1.0, size=(obs.shape[0], 2)).astype(np.float32)


class _Predictor:
    """Any object with SB3's ``predict``; optional observation normalisation."""

    def __init__(self, model: Any, normalize: Callable[[Obs], Obs] | None = None, name: str = "policy") -> None:
        self._model = model
        self._normalize = normalize
        self._name = name
        self._state: Any = None
        space = getattr(model, "observation_space", None)
        shape = getattr(space, "shape", None)
        #: observation width the model takes (17 for the -v0 layout, 27 for -v1); the runner
        #: passes that many leading columns
        self.obs_dim: int | None = int(shape[0]) if shape is not None and len(shape) == 1 else None

    def act(self, obs: Obs, episode_start: NDArray[np.bool_]) -> Act:
        x = self._normalize(obs) if self._normalize is not None else obs
        try:
            action, self._state = self._model.predict(x, state=self._state, episode_start=episode_start,
                                                      deterministic=True)
        except Exception as e:
            raise RuntimeError(f"policy {self._name!r}: predict() raised {_why(e)}") from e
        return _actions(action, obs.shape[0], self._name)


class _Portable:
    """An SB3 agent acting through :func:`portable_network` (its observation statistics
    included)."""

    def __init__(self, net: Mlp, name: str) -> None:
        self._net = net
        self._name = name
        #: observation width the network takes (see :class:`_Predictor`)
        self.obs_dim: int = net.obs_dim

    def act(self, obs: Obs, episode_start: NDArray[np.bool_]) -> Act:
        try:
            return self._net.act(np.ascontiguousarray(obs, dtype=np.float32))
        except ValueError as e:
            raise ValueError(f"policy {self._name!r}: {e}") from e


class _Callable:
    def __init__(self, fn: Callable[[Obs], Any], name: str = "policy") -> None:
        self._fn = fn
        self._name = name

    def act(self, obs: Obs, episode_start: NDArray[np.bool_]) -> Act:
        try:
            out = self._fn(obs)
        except Exception as e:
            raise RuntimeError(f"policy {self._name!r} raised {_why(e)}") from e
        return _actions(out, obs.shape[0], self._name)


def _why(e: BaseException) -> str:
    """``Type: first line of the message`` (torch's unpickling errors: the line that says
    what was wrong)."""
    text = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
    marker = "WeightsUnpickler error:"
    if marker in text:
        text = text.split(marker, 1)[1]
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return f"{type(e).__name__}: {lines[0]}" if lines else type(e).__name__


def _actions(out: Any, n: int, name: str) -> Act:
    """A policy's output as an ``(n, 2)`` float32 batch, or a ValueError naming the policy."""
    try:
        a = np.asarray(out, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise ValueError(f"policy {name!r} returned {type(out).__name__}, not an array of actions ({e})") from e
    if a.size != 2 * n:
        raise ValueError(f"policy {name!r} returned actions of shape {a.shape} for {n} observations, "
                         f"expected {(n, 2)}")
    return a.reshape(n, 2)


class _Baseline(_Predictor):
    """A built-in controller: it acts through its predictor, and the benchmark runner plays its
    whole closed loop in Rust instead (``baseline_params``; the same episodes bit for bit)."""

    def __init__(self, model: Any, name: str) -> None:
        super().__init__(model, name=name)
        #: the controller's gains (``ControllerParams``), for the runner's Rust rollout
        self.baseline_params: dict[str, float] = dict(model.params)


def _baseline(kind: str, gains: str) -> Callable[[dict[str, Any], int], BuiltPolicy]:
    def build(config: dict[str, Any], seed: int) -> BuiltPolicy:
        from auv_gym import controllers

        cls = controllers.NFTSM if kind == "nftsm" else controllers.NTSMC
        return _Baseline(cls.from_config(config, gains=gains), name=f"{kind.upper()} ({gains} gains)")

    return build


#: The stable-baselines3 algorithms a model archive may hold (their class names).
SB3_ALGOS: tuple[str, ...] = ("PPO", "SAC", "TD3", "A2C", "DDPG")


def run_record(path: Path) -> Path | None:
    """The run record (``run.json``) of the model archive ``path``: beside it (a run folder's
    ``model.zip``), or in the run folder above ``checkpoints/`` for a checkpoint; ``None`` when
    there is none (a bare ``.zip``)."""
    for folder in (path.parent, path.parent.parent if path.parent.name == "checkpoints" else None):
        if folder is not None and (folder / "run.json").is_file():
            return folder / "run.json"
    return None


def sb3_algorithm(path: Path) -> str:
    """The SB3 algorithm class name (one of :data:`SB3_ALGOS`) of the model archive ``path``.

    It is read from the run record that ``auv-gym train`` writes (``run.json``'s ``algo``, see
    :func:`run_record`; every shipped agent has one). Only for a bare ``.zip`` without a run
    record is it told from the hyperparameters stored in the archive's ``data`` record (PPO:
    ``clip_range``; SAC: ``target_entropy``; TD3: ``policy_delay``; A2C: ``n_steps`` without
    ``clip_range``; DDPG: a replay buffer without those), a guess that a future SB3 could break.

    Raises:
        ValueError: the run record is unreadable or names another algorithm; or, without one,
            the archive is unreadable or its algorithm cannot be told.
    """
    record = run_record(path)
    if record is not None:
        try:
            algo = json.loads(record.read_text(encoding="utf-8")).get("algo")
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError) as e:
            raise ValueError(f"{record}: not a readable run record ({e})") from e
        if not isinstance(algo, str) or algo.upper() not in SB3_ALGOS:
            raise ValueError(f"{record}: invalid algo = {algo!r}: expected one of "
                             f"{[a.lower() for a in SB3_ALGOS]}")
        return algo.upper()
    try:
        with zipfile.ZipFile(path) as zf:
            data = json.loads(zf.read("data"))
    except (OSError, zipfile.BadZipFile, KeyError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a readable stable-baselines3 model archive ({e})") from e
    if "clip_range" in data:
        return "PPO"
    if "target_entropy" in data:
        return "SAC"
    if "policy_delay" in data:
        return "TD3"
    if "n_steps" in data:
        return "A2C"
    if "buffer_size" in data:
        return "DDPG"
    raise ValueError(f"{path}: cannot tell which stable-baselines3 algorithm saved this model")


def vecnormalize_path(path: Path) -> Path:
    """Where the VecNormalize statistics of the model archive ``path`` are: ``vecnormalize.pkl``
    beside it, or for a checkpoint that SB3's ``CheckpointCallback`` saved
    (``<prefix>_<n>_steps.zip``) the ``<prefix>_vecnormalize_<n>_steps.pkl`` beside it."""
    m = re.fullmatch(r"(.+)_(\d+)_steps", path.stem)
    if m is not None:
        ckpt = path.with_name(f"{m.group(1)}_vecnormalize_{m.group(2)}_steps.pkl")
        if ckpt.exists():
            return ckpt
    return path.with_name("vecnormalize.pkl")


def _load_sb3_model(path: Path, algo: str) -> Any:
    """The model in ``path``; a ValueError naming the file if it cannot be loaded."""
    try:
        import stable_baselines3
    except ImportError as e:
        raise ImportError(f"{path}: scoring a stable-baselines3 model needs stable-baselines3: "
                          "pip install 'auv-gym[sb3]'") from e
    try:
        model = getattr(stable_baselines3, algo).load(str(path), device="cpu")
    except Exception as e:
        raise ValueError(f"{path}: cannot load the {algo} model ({_why(e)})") from e
    space = getattr(model, "action_space", None)
    if getattr(space, "shape", None) != (2,):
        raise ValueError(f"{path}: the model's action space is {space}, expected a Box of shape (2,)")
    return model


def portable_network(model: Any, vecnormalize: Any = None) -> Mlp | None:
    """The deterministic action of the stable-baselines3 ``model`` (``predict(obs,
    deterministic=True)``), with the observation normalisation of ``vecnormalize`` (SB3's
    ``VecNormalize``, or None), as an :class:`auv_gym._core.Mlp`: the same network in double
    precision with a fixed order of operations, whose actions are the same bits on every
    machine (torch's float32 kernels round differently under AVX2 and AVX-512). They agree
    with torch's to float32 rounding (about 1e-6).

    Covered: PPO and A2C (``ActorCriticPolicy`` without gSDE: the Gaussian's mean, clipped to
    the action space), SAC (without gSDE: ``tanh`` of the mean, rescaled to the action space),
    TD3 and DDPG (the actor, rescaled), each with a flattening feature extractor and an MLP of
    ``Linear``, ``Tanh`` and ``ReLU`` layers, on a 1-D observation Box and a ``(2,)`` action Box.
    For anything else (a CNN, another activation, a Dict observation space) this returns None,
    and the caller falls back to torch.
    """
    from auv_gym._core import Mlp as _Mlp

    try:
        from stable_baselines3.common.policies import ActorCriticPolicy
        from stable_baselines3.common.torch_layers import FlattenExtractor
        from stable_baselines3.sac.policies import SACPolicy
        from stable_baselines3.td3.policies import TD3Policy
        from torch import nn
    except ImportError:
        return None
    pol = getattr(model, "policy", None)
    obs_space, act_space = getattr(model, "observation_space", None), getattr(model, "action_space", None)
    if len(getattr(obs_space, "shape", ()) or ()) != 1 or getattr(act_space, "shape", None) != (2,):
        return None
    modules: list[Any]
    if isinstance(pol, ActorCriticPolicy):
        if pol.use_sde or pol.squash_output or not isinstance(pol.pi_features_extractor, FlattenExtractor):
            return None
        modules, squash = [*pol.mlp_extractor.policy_net, pol.action_net], "clip"
    elif isinstance(pol, SACPolicy):
        sac = pol.actor
        if sac.use_sde or not isinstance(sac.features_extractor, FlattenExtractor):
            return None
        modules, squash = [*sac.latent_pi, sac.mu], "tanh"
    elif isinstance(pol, TD3Policy):
        td3 = pol.actor
        mods: list[Any] = list(td3.mu) if isinstance(td3.mu, nn.Sequential) else []
        if not isinstance(td3.features_extractor, FlattenExtractor) or not mods or not isinstance(mods[-1], nn.Tanh):
            return None
        modules, squash = mods[:-1], "tanh"
    else:
        return None
    layers: list[tuple[NDArray[np.float64], NDArray[np.float64], str]] = []
    for m in modules:
        if isinstance(m, nn.Linear) and m.bias is not None:
            w = m.weight.detach().cpu().numpy().astype(np.float64)
            b = m.bias.detach().cpu().numpy().astype(np.float64)
            layers.append((np.ascontiguousarray(w), np.ascontiguousarray(b), "identity"))
        elif isinstance(m, (nn.Tanh, nn.ReLU)) and layers and layers[-1][2] == "identity":
            layers[-1] = (*layers[-1][:2], "tanh" if isinstance(m, nn.Tanh) else "relu")
        elif not isinstance(m, (nn.Identity, nn.Flatten)):
            return None
    if not layers or layers[-1][2] != "identity":
        return None
    norm = None
    if vecnormalize is not None and getattr(vecnormalize, "norm_obs", False):
        rms = vecnormalize.obs_rms
        mean, var = getattr(rms, "mean", None), getattr(rms, "var", None)
        if not isinstance(mean, np.ndarray) or not isinstance(var, np.ndarray):
            return None
        norm = (np.ascontiguousarray(mean, dtype=np.float64), np.ascontiguousarray(var, dtype=np.float64),
                float(vecnormalize.epsilon), float(vecnormalize.clip_obs))
    low = np.asarray(getattr(act_space, "low", None), dtype=np.float64)
    high = np.asarray(getattr(act_space, "high", None), dtype=np.float64)
    if low.shape != (2,) or high.shape != (2,):
        return None
    return _Mlp(layers, squash, (float(low[0]), float(low[1])), (float(high[0]), float(high[1])), norm)


def _load_vecnormalize(path: Path) -> Any:
    """The VecNormalize statistics pickled in ``path``; a ValueError naming the file if it
    cannot be read or holds something else."""
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with path.open("rb") as f:
            vn = pickle.load(f)
    except Exception as e:
        raise ValueError(f"{path}: cannot read the VecNormalize statistics ({_why(e)})") from e
    if not isinstance(vn, VecNormalize):
        raise ValueError(f"{path}: holds a {type(vn).__module__}.{type(vn).__name__}, expected the pickled "
                         "VecNormalize statistics that stable-baselines3 saves")
    return vn


class _LoadedOnce:
    """The model and VecNormalize statistics of an SB3 archive, loaded on first use and then
    shared by every scenario's policy in this process, with the portable network made from
    them: an MLP policy and statistics in evaluation mode hold no state between calls, and
    loading is a large part of scoring an agent (SB3 builds and initialises the network before
    it reads the weights). Not pickled: a copy sent to another process (a Ray task) loads its
    own."""

    def __init__(self, path: Path, algo: str, norm_path: Path) -> None:
        self._path, self._algo, self._norm_path = path, algo, norm_path
        self._pair: tuple[Any, Any] | None = None
        self._net: tuple[Mlp | None] | None = None

    def get(self) -> tuple[Any, Any]:
        """``(model, vecnormalize or None)``."""
        if self._pair is None:
            model = _load_sb3_model(self._path, self._algo)
            vn = None
            if self._norm_path.exists():
                vn = _load_vecnormalize(self._norm_path)
                vn.training = False
            self._pair = (model, vn)
        return self._pair

    def network(self) -> Mlp | None:
        """:func:`portable_network` of the model and statistics (None if it does not cover it)."""
        if self._net is None:
            self._net = (portable_network(*self.get()),)
        return self._net[0]

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_pair": None, "_net": None}


#: the policies already warned of falling back to torch (once per name and process)
_warned_torch: set[str] = set()


def sb3_policy_builder(path: Path, name: str | None = None) -> Callable[..., BuiltPolicy]:
    """The builder of a :class:`PolicySpec` for the stable-baselines3 model archive ``path``:
    the algorithm is read now from the run record, else told from the archive (see
    :func:`sb3_algorithm`), and the VecNormalize statistics beside the archive
    (:func:`vecnormalize_path`), if present, normalise the observations. The
    builder takes ``(config, seed, inference="portable")``: with ``"portable"`` the network acts
    through :func:`portable_network` (through torch, with a warning, if it is not one that
    covers), with ``"torch"`` through the model's ``predict``; pass it to
    ``PolicySpec(..., inference_aware=True)``. The model is loaded now, so that a broken file
    is an error before any scenario runs, and every scenario's policy shares it (a copy of the
    builder in another process loads its own). ``name`` (default: the folder of a
    ``model.zip``, else the file's stem) names the policy in errors.

    Raises:
        ValueError: ``path`` is not a readable SB3 model archive.
        ImportError: stable-baselines3 is not installed (the message says what to install).
    """
    return _sb3_builder(path, name)[0]


def sb3_policy_spec(path: Path, name: str | None = None) -> PolicySpec:
    """The :class:`~auv_gym.benchmark.PolicySpec` (kind ``"sb3"``) of the stable-baselines3 model
    archive ``path``, built by ``sb3_policy_builder`` (``name`` as there). Its
    :meth:`~auv_gym.benchmark.PolicySpec.rows_independent` is true under the portable inference
    when the network is one :func:`~auv_gym.benchmark.policies.portable_network` covers, so the
    Ray backend splits its scenarios into chunks of episodes like the controllers'.

    Raises:
        ValueError: ``path`` is not a readable SB3 model archive.
        ImportError: stable-baselines3 is not installed (the message says what to install).
    """
    build, loaded, name = _sb3_builder(path, name)

    def rows_independent(inference: str) -> bool:
        return inference == "portable" and loaded.network() is not None

    return PolicySpec(name, build, "sb3", inference_aware=True, rows_independent=rows_independent)


def _sb3_builder(path: Path, name: str | None) -> tuple[Callable[..., BuiltPolicy], _LoadedOnce, str]:
    """:func:`sb3_policy_builder`'s builder, its loaded model and the policy's name."""
    if importlib.util.find_spec("stable_baselines3") is None:
        raise ImportError(f"scoring the SB3 model {path} needs stable-baselines3: pip install 'auv-gym[sb3]'")
    # agents are stored as <name>/model.zip: name them after their folder
    label: str = name if name is not None else (
        path.parent.name if path.stem == "model" and path.parent.name else path.stem)
    algo = sb3_algorithm(path)
    norm_path = vecnormalize_path(path)

    loaded = _LoadedOnce(path, algo, norm_path)

    def build(config: dict[str, Any], seed: int, inference: str = "portable") -> BuiltPolicy:
        model, vn = loaded.get()
        if inference == "portable":
            net = loaded.network()
            if net is not None:
                return _Portable(net, label)
            if label not in _warned_torch:
                _warned_torch.add(label)
                warnings.warn(f"policy {label!r}: its network is not one the portable inference covers "
                              "(see auv_gym.benchmark.policies.portable_network); it acts through torch, "
                              "whose float32 results depend on the CPU", RuntimeWarning, stacklevel=2)
        normalize = None
        if vn is not None:
            stats = vn

            def normalize(obs: Obs) -> Obs:
                out: Obs = np.asarray(stats.normalize_obs(obs), dtype=np.float32)
                return out

        return _Predictor(model, normalize, label)

    # load once now, so that a broken file is an error before any scenario runs
    build({}, 0, "torch")
    return build, loaded, label


def load_policy(spec: str) -> PolicySpec:
    """Resolves a policy spec (see the module docstring).

    Raises:
        ValueError: unknown name, unreadable model file or unimportable callable.
    """
    s = spec.strip()
    low = s.lower()
    if low in ("nftsm", "ntsmc"):
        return PolicySpec(low.upper(), _baseline(low, "tuned"), "baseline")
    if low in ("nftsm-paper", "ntsmc-paper"):
        kind = low.split("-")[0]
        return PolicySpec(f"{kind.upper()} (paper gains)", _baseline(kind, "paper"), "baseline")
    if low == "zero":
        return PolicySpec("zero", lambda c, s_: _Zero(), "reference")
    if low == "random":
        return PolicySpec("random", lambda c, s_: _Random(s_), "reference")
    from auv_gym import agents

    if s in agents.names():
        return agents.load(s)
    if low.endswith(".zip"):
        path = Path(s)
        if not path.is_file():
            raise ValueError(f"policy file {s!r} does not exist")
        return sb3_policy_spec(path)
    if ":" in s:
        mod_name, _, attr = s.partition(":")
        try:
            obj = getattr(importlib.import_module(mod_name), attr)
        except (ImportError, AttributeError) as e:
            raise ValueError(f"cannot import policy {s!r}: {e}") from e
        if hasattr(obj, "predict"):
            return PolicySpec(s, lambda c, s_: _Predictor(obj, name=s), "python")
        if callable(obj):
            return PolicySpec(s, lambda c, s_: _Callable(obj, s), "python")
        raise ValueError(f"{s!r} is neither callable nor has a predict method")
    raise ValueError(
        f"unknown policy {spec!r}: expected nftsm, ntsmc, nftsm-paper, ntsmc-paper, zero, random, "
        f"a shipped agent ({', '.join(agents.names())}), a path to an SB3 .zip, or module:attribute"
    )


def from_object(obj: Any, name: str = "policy") -> PolicySpec:
    """A policy spec for a Python object: an SB3 model or predictor (has ``predict``), a
    callable on observation batches, or a factory ``f(config) -> predictor`` marked by the
    attribute ``per_scenario = True``."""
    if getattr(obj, "per_scenario", False):
        return PolicySpec(name, lambda c, s_: _Predictor(obj(c), name=name), "python")
    if hasattr(obj, "predict"):
        return PolicySpec(name, lambda c, s_: _Predictor(obj, name=name), "python")
    if callable(obj):
        return PolicySpec(name, lambda c, s_: _Callable(obj, name), "python")
    raise TypeError(f"cannot score {type(obj).__name__}: need predict(), a callable, or a PolicySpec")
