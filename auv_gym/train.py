"""``auv-gym train``: train PPO or SAC (stable-baselines3) on the native vector env.

Hyperparameters come from a versioned TOML config: by default the one shipped in the package
for the algorithm (``auv_gym/configs/<algo>.toml``, :func:`default_config_path`), or ``--config``.
A run folder holds ``model.zip`` and ``vecnormalize.pkl`` (the observation and reward
normalisation statistics), ``checkpoints/`` (SB3's ``CheckpointCallback``:
``model_<steps>_steps.zip`` with ``model_vecnormalize_<steps>_steps.pkl`` beside it, and for
SAC the newest checkpoint's replay buffer ``model_replay_buffer_<steps>_steps.pkl``), TensorBoard
logs under ``tb/``, ``evaluations.csv`` (periodic scores on held-out benchmark scenarios) and
``run.json`` (the exact command, the algorithm, config, versions, hardware and wall time; the
benchmark reads the algorithm of a saved agent from it). ``--resume`` continues from the newest
checkpoint of the run folder. A config's ``[[curriculum]]`` tables change the training env from
given step counts on (:func:`stage_env_kwargs`; docs: Training, "Curricula"). The progress bar is
SB3's (``tqdm`` and ``rich``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import sys
import time
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

#: The algorithms with a config shipped in the package (``auv_gym/configs/<algo>.toml``).
ALGOS: tuple[str, ...] = ("ppo", "sac")


def default_config_path(algo: str) -> Path:
    """The config shipped in the package for ``algo`` (``auv_gym/configs/<algo>.toml``), the one
    the reference agents were trained with.

    Raises:
        ValueError: ``algo`` is not one of :data:`ALGOS`.
        FileNotFoundError: the package lacks the file (a broken install).
    """
    if algo not in ALGOS:
        raise ValueError(f"invalid algo = {algo!r}: expected one of {', '.join(ALGOS)}")
    p = resources.files("auv_gym").joinpath(f"configs/{algo}.toml")
    if not isinstance(p, Path) or not p.is_file():
        raise FileNotFoundError(f"the package's config for {algo} is missing ({p}); reinstall auv-gym or pass --config")
    return p


def load_config(path: Path) -> dict[str, Any]:
    with path.open("rb") as f:
        try:
            cfg = tomllib.load(f)
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"{path}: invalid TOML: {e}") from None
    for key in ("version", "algo", "env", "vec", "hyperparameters"):
        if key not in cfg:
            raise ValueError(f"{path}: missing key {key!r}")
    if cfg["algo"] not in ("ppo", "sac"):
        raise ValueError(f"{path}: invalid algo = {cfg['algo']!r}: expected 'ppo' or 'sac'")
    _check_curriculum(path, cfg.get("curriculum"))
    return cfg


def _check_curriculum(path: Path, stages: Any) -> None:
    """A config's ``[[curriculum]]`` stages: each a table with ``from_steps`` (a whole number
    of steps, increasing from stage to stage) and ``env_kwargs`` (a non-empty table)."""
    if stages is None:
        return
    if not isinstance(stages, list) or not stages:
        raise ValueError(f"{path}: invalid curriculum = {stages!r}: expected one or more [[curriculum]] tables")
    prev = 0
    for i, st in enumerate(stages):
        where = f"curriculum[{i}]"
        if not isinstance(st, dict):
            raise ValueError(f"{path}: invalid {where} = {st!r}: expected a table with from_steps and env_kwargs")
        unknown = sorted(set(st) - {"from_steps", "env_kwargs"})
        if unknown:
            raise ValueError(f"{path}: unknown key {where}.{unknown[0]}: expected from_steps and env_kwargs")
        n = st.get("from_steps")
        if isinstance(n, bool) or not isinstance(n, int) or not prev < n <= TIMESTEPS_MAX:
            raise ValueError(f"{path}: invalid {where}.from_steps = {n!r}: must be a whole number of steps in "
                             f"[{prev + 1}, {TIMESTEPS_MAX:.0e}] (after the previous stage's)")
        kw = st.get("env_kwargs")
        if not isinstance(kw, dict) or not kw:
            raise ValueError(f"{path}: invalid {where}.env_kwargs = {kw!r}: expected a non-empty table of env "
                             "keyword arguments")
        prev = n


def stage_env_kwargs(cfg: dict[str, Any]) -> list[tuple[int, dict[str, Any]]]:
    """The training env's keyword arguments of each stage of a config's curriculum, as
    ``(first step, env_kwargs)``: the config's ``[env_kwargs]`` from step 0, then, from each
    ``[[curriculum]]`` stage's ``from_steps`` on, the previous stage's updated with the stage's
    ``env_kwargs`` (key by key: a stage that names ``init`` replaces the whole ``init``)."""
    kw = dict(cfg.get("env_kwargs", {}))
    out = [(0, kw)]
    for st in cfg.get("curriculum", []):
        kw = {**kw, **st["env_kwargs"]}
        out.append((int(st["from_steps"]), kw))
    return out


def stage_seed(seed: int, stage: int) -> int:
    """The seed of the training env of curriculum stage ``stage`` (0: the run's seed; a later
    stage's env starts new episode streams, derived from the run's seed and the stage)."""
    if stage == 0:
        return seed
    import numpy as np

    return int(np.random.SeedSequence([seed, stage]).generate_state(1)[0])


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any], vec: dict[str, Any],
                 norm_path: Path | None = None, training: bool = True, gamma: float = 0.99) -> Any:
    """The SB3 adapter over one native batch (it reports episodes as SB3's Monitor does: no
    VecMonitor), wrapped in VecNormalize as configured (its reward normalisation discounts
    with the algorithm's ``gamma``)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from auv_gym.wrappers.sb3 import make_sb3_vec_env

    venv: Any = make_sb3_vec_env(env_id, num_envs=n_envs, seed=seed, **env_kwargs)
    if norm_path is not None and norm_path.is_file():
        venv = VecNormalize.load(str(norm_path), venv)
        venv.training = training
        return venv
    if vec.get("normalize_obs", False) or vec.get("normalize_reward", False):
        venv = VecNormalize(venv, norm_obs=bool(vec.get("normalize_obs", False)),
                            norm_reward=bool(vec.get("normalize_reward", False)),
                            clip_obs=float(vec.get("clip_obs", 10.0)), gamma=gamma, training=training)
    return venv


def build_model(cfg: dict[str, Any], venv: Any, seed: int, tb: str | None) -> Any:
    import torch
    from stable_baselines3 import PPO, SAC

    hp = dict(cfg["hyperparameters"])
    net_arch = hp.pop("net_arch", [64, 64])
    policy_kwargs: dict[str, Any] = {"net_arch": net_arch, "activation_fn": torch.nn.Tanh}
    if cfg["algo"] == "ppo":
        if "log_std_init" in hp:
            policy_kwargs["log_std_init"] = hp.pop("log_std_init")
        return PPO("MlpPolicy", venv, seed=seed, verbose=0, tensorboard_log=tb, device="cpu",
                   policy_kwargs=policy_kwargs, **hp)
    policy_kwargs["activation_fn"] = torch.nn.ReLU
    return SAC("MlpPolicy", venv, seed=seed, verbose=0, tensorboard_log=tb, device="cpu",
               policy_kwargs=policy_kwargs, **hp)


#: The file names of a checkpoint, as SB3's ``CheckpointCallback`` writes them under
#: ``checkpoints/``: ``model_<steps>_steps.zip`` with ``model_vecnormalize_<steps>_steps.pkl``
#: beside it (when the env is normalised).
CHECKPOINT_PREFIX = "model"
_CHECKPOINT = re.compile(rf"{CHECKPOINT_PREFIX}_(\d+)_steps\.zip")


def make_callbacks(out: Path, cfg: dict[str, Any], every_ckpt: int, n_envs: int) -> Any:
    """SB3's ``CheckpointCallback`` (with the VecNormalize statistics) every ``every_ckpt``
    environment steps, rounded down to whole vector steps of ``n_envs`` (at least one), and
    the periodic held-out evaluation of the config's ``[eval]``."""
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback

    class HeldOutEval(BaseCallback):
        """Scores the model on the held-out scenarios every ``eval.every_steps`` steps."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = int(cfg.get("eval", {}).get("every_steps", 0)) or None
            self.t0 = time.perf_counter()
            #: seconds spent in the evaluations themselves (not training time)
            self.eval_s = 0.0

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            if self.next_eval is not None and n >= self.next_eval:
                self.next_eval = (n // int(cfg["eval"]["every_steps"]) + 1) * int(cfg["eval"]["every_steps"])
                t = time.perf_counter()
                evaluate_into(self.model, out, cfg, n, self.logger, wall_time_s=t - self.t0 - self.eval_s)
                self.eval_s += time.perf_counter() - t
            return True

    class Checkpoints(CheckpointCallback):
        """SB3's checkpoints; an off-policy algorithm's replay buffer is saved with each one,
        and only the newest buffer is kept (SAC's holds up to ``buffer_size`` transitions, about
        80 MB for the shipped configs)."""

        def _on_step(self) -> bool:
            saved = self.n_calls % self.save_freq == 0
            cont = super()._on_step()
            if saved and self.save_replay_buffer:
                newest = Path(self._checkpoint_path("replay_buffer_", extension="pkl"))
                for p in Path(self.save_path).glob(f"{CHECKPOINT_PREFIX}_replay_buffer_*_steps.pkl"):
                    if p != newest:
                        p.unlink(missing_ok=True)
            return bool(cont)

    ckpt = Checkpoints(save_freq=max(every_ckpt // n_envs, 1), save_path=str(out / "checkpoints"),
                       name_prefix=CHECKPOINT_PREFIX, save_vecnormalize=True,
                       save_replay_buffer=cfg.get("algo") == "sac")
    return CallbackList([ckpt, HeldOutEval()])


def replay_buffer_of(checkpoint: Path) -> Path | None:
    """The replay buffer saved with a checkpoint (``model_replay_buffer_<n>_steps.pkl`` beside
    ``model_<n>_steps.zip``), or ``None`` when there is none (PPO, a checkpoint of a SAC run
    made before this version, or an older checkpoint of the run: only the newest keeps it)."""
    n = checkpoint_steps(checkpoint)
    if n is None or checkpoint.parent.name != "checkpoints":
        return None
    p = checkpoint.parent / f"{CHECKPOINT_PREFIX}_replay_buffer_{n}_steps.pkl"
    return p if p.is_file() else None


def save_run(model: Any, folder: Path) -> None:
    """Saves ``model.zip`` and, when the env is normalised, ``vecnormalize.pkl`` beside it."""
    from stable_baselines3.common.vec_env import VecNormalize

    folder.mkdir(parents=True, exist_ok=True)
    model.save(str(folder / "model.zip"))
    env = model.get_env()
    if isinstance(env, VecNormalize):
        env.save(str(folder / "vecnormalize.pkl"))


def evaluate_into(model: Any, out: Path, cfg: dict[str, Any], step: int, logger: Any = None,
                  wall_time_s: float | None = None) -> float:
    """Scores the current model on the config's ``[eval]`` scenarios of its ``suite`` (default
    ``"v0"``, the evaluation seeds; ``"v0-validation"``: the same scenarios on validation seeds,
    what configs from version 2 use) and appends a row to evaluations.csv: the steps, the score
    (column ``heldout_score``: no evaluation episode is a training episode), its mean error,
    the training wall time so far (``wall_time_s``, the evaluations' own time left out; empty
    when not measured) and the suite."""
    import numpy as np
    from stable_baselines3.common.vec_env import VecNormalize

    from auv_gym.benchmark import run_benchmark
    from auv_gym.benchmark.policies import PolicySpec, _Predictor

    env = model.get_env()
    norm = env.normalize_obs if isinstance(env, VecNormalize) else None

    def build(config: dict[str, Any], seed: int) -> Any:
        return _Predictor(model, (lambda o: np.asarray(norm(o), dtype=np.float32)) if norm else None)

    spec = PolicySpec("agent", build, "sb3")
    ev = cfg.get("eval", {})
    suite = str(ev.get("suite", "v0"))
    res = run_benchmark([spec], suite=suite, scenarios=ev.get("scenarios"), episodes=int(ev.get("episodes", 4)),
                        progress=False)
    score = float(res.scores["agent"]["suite_score"])
    rms = float(np.mean([res.summary["agent"][s]["score_error_m"]["mean"] for s in res.summary["agent"]]))
    path = out / "evaluations.csv"
    new = not path.exists()
    wall = "" if wall_time_s is None else f"{wall_time_s:.1f}"
    with path.open("a") as f:
        if new:
            f.write("timesteps,heldout_score,heldout_rms_error_m,wall_time_s,suite\n")
        f.write(f"{step},{score:.6f},{rms:.6f},{wall},{suite}\n")
    if logger is not None:
        logger.record("eval/heldout_score", score)
        logger.record("eval/heldout_rms_error_m", rms)
    return score


def _switch_env(model: Any, old: Any, new: Any) -> Any:
    """Gives ``model`` the next curriculum stage's training env ``new`` in place of ``old``,
    with ``old``'s VecNormalize statistics (the policy's observation scale carries on); the
    next ``learn`` resets the new env."""
    import copy

    from stable_baselines3.common.vec_env import VecNormalize

    if isinstance(old, VecNormalize) and isinstance(new, VecNormalize):
        new.obs_rms = copy.deepcopy(old.obs_rms)
        new.ret_rms = copy.deepcopy(old.ret_rms)
    model.set_env(new)
    old.close()
    return new


def checkpoint_steps(path: Path) -> int | None:
    """The step count of a checkpoint archive, from its name: SB3's ``model_<n>_steps.zip`` or,
    for runs saved before this version, ``step_<n>/model.zip``; ``None`` for another file."""
    m = _CHECKPOINT.fullmatch(path.name)
    if m is not None:
        return int(m.group(1))
    if path.name == "model.zip" and path.parent.name.startswith("step_") and path.parent.name[5:].isdigit():
        return int(path.parent.name[5:])
    return None


def latest_checkpoint(out: Path) -> tuple[Path, Path] | None:
    """The newest checkpoint of the run folder ``out``: ``(model archive, VecNormalize
    statistics)`` (the statistics' file may be absent for an unnormalised env), by step count
    (:func:`checkpoint_steps`); ``None`` when there is none. Reads SB3's
    ``checkpoints/model_<n>_steps.zip`` and, for runs saved before this version,
    ``checkpoints/step_<n>/model.zip``."""
    found: list[tuple[int, Path, Path]] = []
    folder = out / "checkpoints"
    for p in [*folder.glob(f"{CHECKPOINT_PREFIX}_*_steps.zip"), *folder.glob("step_*/model.zip")]:
        n = checkpoint_steps(p)
        if n is not None:
            norm = (folder / f"{CHECKPOINT_PREFIX}_vecnormalize_{n}_steps.pkl" if p.parent == folder
                    else p.parent / "vecnormalize.pkl")
            found.append((n, p, norm))
    if not found:
        return None
    _, model, norm = max(found)
    return model, norm


def train(algo: str, env_id: str | None, timesteps: int, seed: int, out: Path, config: Path | None = None,
          resume: bool = False, progress: bool = True, tensorboard: bool = True, eval_enabled: bool = True,
          checkpoint_every: int = 100_000, randomization: str | None = None) -> dict[str, Any]:
    """Trains one agent and returns its run record (also written to ``run.json``).
    ``randomization`` (a preset name or a .json/.toml path, see :mod:`auv_gym.randomization`)
    replaces the env's domain randomisation; it is recorded, resolved, in the run's config."""
    import stable_baselines3
    import torch

    if isinstance(timesteps, bool) or not isinstance(timesteps, int) or timesteps < 1:
        raise ValueError(f"invalid timesteps = {timesteps!r}: must be a whole number >= 1")
    if isinstance(checkpoint_every, bool) or not isinstance(checkpoint_every, int) or checkpoint_every < 1:
        raise ValueError(f"invalid checkpoint_every = {checkpoint_every!r}: must be a whole number of steps >= 1")
    cfg_path = config or default_config_path(algo)
    # the packaged config is recorded by its place in the package, not the machine's install path
    cfg_name = str(cfg_path) if config else f"auv_gym/configs/{algo}.toml"
    cfg = load_config(cfg_path)
    if cfg["algo"] != algo:
        raise ValueError(f"config {cfg_path} is for {cfg['algo']!r}, not {algo!r}")
    env_id = env_id or str(cfg["env"])
    if randomization is not None:
        from auv_gym.randomization import resolve

        cfg = {**cfg, "env_kwargs": {**cfg.get("env_kwargs", {}), "randomization": resolve(randomization)}}
    if not eval_enabled:
        cfg = {**cfg, "eval": {}}
    threads = cfg.get("torch", {}).get("threads", 1)
    if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= 256:
        raise ValueError(f"invalid torch.threads = {threads!r}: must be a whole number in [1, 256]")
    stages = stage_env_kwargs(cfg)
    if len(stages) > 1:
        # every stage's env is built once before training: a bad stage fails now, not hours in
        for i, (_, kw) in enumerate(stages[1:]):
            try:
                make_vec_env(env_id, 1, seed, kw, {}).close()
            except (ValueError, TypeError) as e:
                raise type(e)(f"{cfg_path}: curriculum[{i}].env_kwargs (the stage's env): {e}") from None
    torch.set_num_threads(threads)
    out.mkdir(parents=True, exist_ok=True)
    tb = str(out / "tb") if tensorboard and _has_tensorboard() else None
    t0 = time.perf_counter()
    ckpt = latest_checkpoint(out) if resume else None
    resumed_buffer: Path | None = None
    vec = cfg["vec"]
    gamma = float(cfg["hyperparameters"].get("gamma", 0.99))
    if progress:
        _check_progress_bar()
    n_envs = int(vec["n_envs"])
    if ckpt is not None:
        from stable_baselines3 import PPO, SAC

        ckpt_model, ckpt_norm = ckpt
        n_done = checkpoint_steps(ckpt_model) or 0
        k = max(i for i, (first, _) in enumerate(stages) if first <= n_done)
        venv = make_vec_env(env_id, n_envs, stage_seed(seed, k), stages[k][1], vec, norm_path=ckpt_norm, gamma=gamma)
        model = (PPO if algo == "ppo" else SAC).load(str(ckpt_model), env=venv, device="cpu",
                                                     tensorboard_log=tb)
        if isinstance(model, SAC):
            buffer = replay_buffer_of(ckpt_model)
            if buffer is not None:
                model.load_replay_buffer(str(buffer))
            else:
                print(f"auv-gym train: warning: {ckpt_model} has no replay buffer beside it; SAC goes on "
                      "from an empty one", file=sys.stderr)
            resumed_buffer = buffer
    else:
        k = 0
        venv = make_vec_env(env_id, n_envs, seed, stages[0][1], vec, gamma=gamma)
        model = build_model(cfg, venv, seed, tb)
    cb = make_callbacks(out, cfg, checkpoint_every, n_envs)
    started: list[dict[str, int]] = []
    first_learn = True
    while True:
        # one learn() per stage; without a curriculum, one learn() to the end, as before
        end = min(stages[k + 1][0], timesteps) if k + 1 < len(stages) else timesteps
        remaining = max(0, end - int(model.num_timesteps))
        if remaining or first_learn:
            model.learn(total_timesteps=remaining, callback=cb, reset_num_timesteps=first_learn and ckpt is None,
                        tb_log_name=f"{algo}_seed{seed}", progress_bar=progress)
        first_learn = False
        if k + 1 >= len(stages) or int(model.num_timesteps) >= timesteps:
            break
        k += 1
        venv = _switch_env(model, venv, make_vec_env(env_id, n_envs, stage_seed(seed, k), stages[k][1], vec,
                                                     gamma=gamma))
        started.append({"stage": k, "from_steps": stages[k][0], "started_at_steps": int(model.num_timesteps)})
    save_run(model, out)
    wall = time.perf_counter() - t0
    record = {
        "command": "auv-gym " + " ".join(sys.argv[1:]) if sys.argv and sys.argv[0].endswith("auv-gym") else None,
        "algo": algo, "env": env_id, "seed": seed, "timesteps": int(model.num_timesteps),
        "wall_time_s": round(wall, 1), "config_file": cfg_name, "config": cfg,
        "resumed_from": str(ckpt[0]) if ckpt else None,
        **({"resumed_replay_buffer": str(resumed_buffer) if resumed_buffer else None}
           if ckpt is not None and algo == "sac" else {}),
        **({"curriculum_stages_started": started} if len(stages) > 1 else {}),
        "versions": {"python": platform.python_version(), "torch": torch.__version__,
                     "stable_baselines3": stable_baselines3.__version__},
        "hardware": {"cpu": cpu_name(), "cores": os.cpu_count(), "torch_threads": torch.get_num_threads()},
    }
    (out / "run.json").write_text(json.dumps(record, indent=1) + "\n")
    return record


def _check_progress_bar() -> None:
    """SB3's progress bar needs tqdm and rich (both in the sb3 extra)."""
    import importlib.util

    missing = [m for m in ("tqdm", "rich") if importlib.util.find_spec(m) is None]
    if missing:
        raise ImportError(f"the progress bar needs {' and '.join(missing)}: pip install 'auv-gym[sb3]' "
                          "(or pass --no-progress)")


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # type: ignore[import-untyped]  # noqa: F401
    except ImportError:
        return False
    return True


TIMESTEPS_MAX = 10**12

DESCRIPTION = """\
Train PPO or SAC (stable-baselines3) on the native vector env.

Hyperparameters come from a versioned TOML config (default: the one shipped for
--algo); its [[curriculum]] tables, if any, change the training env from a given
step on (e.g. auv_gym/configs/ppo_curriculum.toml). The run folder --out holds
model.zip and vecnormalize.pkl (the observation and reward normalisation
statistics), checkpoints/ (model_<steps>_steps.zip with
model_vecnormalize_<steps>_steps.pkl beside it; for SAC, the newest one's
replay buffer too), TensorBoard logs under tb/, evaluations.csv (periodic
scores on held-out benchmark scenarios) and run.json (the exact command,
algorithm, config, versions, hardware and wall time).

--resume continues from the newest checkpoint in --out. Its model.zip and
vecnormalize.pkl are pickled and run code when loaded: only resume runs whose
folder you trust.

Needs the sb3 extra: pip install 'auv-gym[sb3]'."""

EPILOG = """\
examples:
  auv-gym train --algo ppo --timesteps 2048 --out runs/ppo_smoke --no-eval
  auv-gym train --algo ppo --timesteps 3e6 --seed 0
  auv-gym train --algo sac --timesteps 1e6 --randomization dr --out runs/sac_dr
  auv-gym train --algo ppo --timesteps 5e6 --seed 0 --resume"""


def _timesteps(text: str) -> int:
    """``--timesteps``: a whole number of steps (``3e6`` allowed) in [1, TIMESTEPS_MAX]."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid number {text!r}") from None
    if not (math.isfinite(v) and v == int(v) and 1 <= v <= TIMESTEPS_MAX):
        raise argparse.ArgumentTypeError(f"{text}: must be a whole number of steps in [1, {TIMESTEPS_MAX:.0e}]")
    return int(v)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from auv_gym.cli import int_in

    p.add_argument("--algo", choices=["ppo", "sac"], required=True, help="the algorithm")
    p.add_argument("--env", default=None, metavar="ID", help="registered id (default: the config's)")
    p.add_argument("--timesteps", type=_timesteps, required=True, metavar="N",
                   help="total environment steps, e.g. 2048 or 3e6")
    p.add_argument("--seed", type=int_in(0, 2**32 - 1), default=0, help="seed of the run (default: 0)")
    p.add_argument("--config", type=Path, default=None, metavar="FILE",
                   help="TOML config (default: the shipped config of --algo)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="run folder (default: runs/<algo>_seed<seed>)")
    p.add_argument("--resume", action="store_true",
                   help="continue from the newest checkpoint in --out (loads pickled files: trust them)")
    p.add_argument("--no-eval", action="store_true", help="skip the periodic held-out evaluation")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--checkpoint-every", type=int_in(1), default=100_000, metavar="N",
                   help="save a checkpoint every N environment steps (rounded down to whole vector steps, "
                        "at least one), N >= 1 (default: 100000)")
    p.add_argument("--randomization", default=None, metavar="SPEC",
                   help="domain randomisation for training: a preset (dr, none) or a .json/.toml file")


def run(args: argparse.Namespace) -> int:
    from auv_gym.cli import UsageError, check_out_dir

    out = check_out_dir(args.out or Path("runs") / f"{args.algo}_seed{args.seed}")
    if args.config is not None and not args.config.is_file():
        raise UsageError(f"--config {args.config}: no such file")
    if args.randomization is not None:
        from auv_gym.randomization import resolve

        try:
            resolve(args.randomization)
        except ValueError as e:
            raise UsageError(str(e)) from e
    try:
        import stable_baselines3  # noqa: F401
    except ImportError as e:
        raise ImportError("training needs stable-baselines3: pip install 'auv-gym[sb3]'") from e
    rec = train(args.algo, args.env, args.timesteps, args.seed, out, config=args.config,
                resume=args.resume, progress=not args.no_progress, eval_enabled=not args.no_eval,
                checkpoint_every=args.checkpoint_every, randomization=args.randomization)
    print(f"trained {rec['algo']} seed {rec['seed']}: {rec['timesteps']} steps in {rec['wall_time_s']} s -> {out}")
    return 0
