"""``auv-gym sweep``: training sweeps on Ray Tune.

A TOML sweep file names the algorithm and env, the seeds, a grid and/or distributions over
hyperparameters, randomisation presets, the timesteps and the CPUs per trial (see
``auv_gym/configs/sweeps/ppo_lr.toml``). Each trial is an ``auv-gym train`` run (the same
config, vector env, model and held-out evaluation as :mod:`auv_gym.train`, called in-process)
that reports its periodic held-out benchmark score (``heldout_score``, the suite score that
``evaluations.csv`` records) to Tune after every ``eval.every_steps`` steps, with a checkpoint
(``model.zip``, ``vecnormalize.pkl``, ``run.json``, ``evaluations.csv``). ASHA early stopping is
optional (``[asha]``). Running the same command again on the same ``--out`` resumes an
interrupted sweep (``Tuner.restore``): finished trials stay, unfinished ones continue from
their last checkpoint. The sweep writes ``results.csv``, ``results.md``, ``sweep.png`` and the
best trial's agent as ``best/`` in the shipped-agent format (``auv-gym bench --policy
<out>/best/model.zip`` scores it).

Sweep file keys::

    name = "ppo_lr"                  # experiment name
    algo = "ppo"                     # ppo or sac
    env = "auv_gym/RandomTracking-v1"  # optional (default: the training config's)
    config = "path/to/ppo.toml"      # optional training config (default: auv-gym train's)
    seeds = [0, 1, 2]
    timesteps = 20000
    cpus_per_trial = 1
    randomization = ["none", "dr"]   # optional presets (or .json/.toml files), a grid axis
    num_samples = 1                  # optional: repeats of the grid, each with fresh draws
    [grid]                           # hyperparameter -> list of values (grid axes)
    learning_rate = [3e-4, 1e-3]
    [distributions]                  # hyperparameter -> {uniform|loguniform|randint = [lo, hi]} or {choice = [...]}
    ent_coef = { loguniform = [1e-4, 1e-2] }
    [hyperparameters]                # fixed overrides of the training config
    n_steps = 64
    [vec]                            # overrides of the config's [vec]
    n_envs = 4
    [eval]                           # overrides of the config's [eval] (every_steps, episodes, scenarios)
    every_steps = 4096
    [asha]                           # optional: ASHA early stopping on heldout_score
    grace_period = 1                 # evaluations before a trial can be stopped
    reduction_factor = 2
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import tempfile
import time
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["EXAMPLE", "METRIC", "load_sweep", "run_sweep"]

METRIC = "heldout_score"
#: the example sweep shipped in the package
EXAMPLE = "ppo_lr"
_KEYS = {"name", "algo", "env", "config", "seeds", "timesteps", "cpus_per_trial", "randomization", "num_samples",
         "grid", "distributions", "hyperparameters", "vec", "eval", "asha"}
_DISTS = ("uniform", "loguniform", "randint", "choice")


def _fail(field: str, value: Any, allowed: str) -> ValueError:
    return ValueError(f"invalid sweep.{field} = {value!r}: {allowed}")


def _is_num(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def example_path(name: str = EXAMPLE) -> Path:
    """A sweep file shipped in ``auv_gym/configs/sweeps``."""
    return Path(str(resources.files("auv_gym") / "configs" / "sweeps" / f"{name}.toml"))


def load_sweep(path: Path) -> dict[str, Any]:
    """Reads and validates a sweep file (see the module docs).

    Raises:
        ValueError: unreadable file, unknown key or a value out of range (named as a dotted path).
    """
    try:
        with path.open("rb") as f:
            sw = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"cannot read sweep file {path}: {e}") from e
    unknown = sorted(set(sw) - _KEYS)
    if unknown:
        raise _fail(unknown[0], sw[unknown[0]], f"unknown key; allowed: {', '.join(sorted(_KEYS))}")
    if sw.get("algo") not in ("ppo", "sac"):
        raise _fail("algo", sw.get("algo"), "expected 'ppo' or 'sac'")
    name = sw.setdefault("name", path.stem)
    if not isinstance(name, str) or not name or "/" in name:
        raise _fail("name", name, "expected a non-empty string without '/'")
    seeds = sw.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) and not isinstance(s, bool)
                                                           and 0 <= s < 2**32 for s in seeds):
        raise _fail("seeds", seeds, "expected a non-empty list of integers in [0, 2**32)")
    sw["seeds"] = seeds
    ts = sw.get("timesteps")
    if not isinstance(ts, int) or isinstance(ts, bool) or not 1 <= ts <= 10**10:
        raise _fail("timesteps", ts, "expected an integer in [1, 1e10]")
    cpus = sw.setdefault("cpus_per_trial", 1)
    if not _is_num(cpus) or not 0 < cpus <= 1024:
        raise _fail("cpus_per_trial", cpus, "expected a number in (0, 1024]")
    ns = sw.setdefault("num_samples", 1)
    if not isinstance(ns, int) or isinstance(ns, bool) or not 1 <= ns <= 10_000:
        raise _fail("num_samples", ns, "expected an integer in [1, 10000]")
    rz = sw.setdefault("randomization", [None])
    if not isinstance(rz, list) or not rz or not all(r is None or isinstance(r, str) for r in rz):
        raise _fail("randomization", rz, "expected a non-empty list of preset names or file paths")
    for table in ("grid", "distributions", "hyperparameters", "vec", "eval", "asha"):
        if not isinstance(sw.setdefault(table, {}), dict):
            raise _fail(table, sw[table], "expected a table")
    for k, v in sw["grid"].items():
        if not isinstance(v, list) or not v:
            raise _fail(f"grid.{k}", v, "expected a non-empty list of values")
    for k, v in sw["distributions"].items():
        if not isinstance(v, dict) or len(v) != 1 or next(iter(v)) not in _DISTS:
            raise _fail(f"distributions.{k}", v, f"expected one of {{{' | '.join(_DISTS)} = [...]}}")
        kind, args = next(iter(v.items()))
        if kind != "choice" and (not isinstance(args, list) or len(args) != 2 or not all(map(_is_num, args))
                                 or not args[0] < args[1] or (kind == "loguniform" and args[0] <= 0)):
            raise _fail(f"distributions.{k}.{kind}", args, "expected [lo, hi] with lo < hi (lo > 0 for loguniform)")
        if kind == "choice" and (not isinstance(args, list) or not args):
            raise _fail(f"distributions.{k}.choice", args, "expected a non-empty list")
    both = sorted(set(sw["grid"]) & set(sw["distributions"]))
    if both:
        raise _fail(f"distributions.{both[0]}", sw["distributions"][both[0]], "already swept in [grid]")
    for k in ("grace_period", "reduction_factor"):
        v = sw["asha"].get(k)
        if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < (1 if k == "grace_period" else 2)):
            raise _fail(f"asha.{k}", v, f"expected an integer >= {1 if k == 'grace_period' else 2}")
    if "config" in sw and not Path(sw["config"]).is_file():
        raise _fail("config", sw["config"], "no such training config file")
    base = trial_config(sw, {})  # validates the merged config and the evaluation settings
    every = int(base["eval"].get("every_steps", 0) or 0)
    if every < 1:
        raise _fail("eval.every_steps", base["eval"].get("every_steps"), "expected a positive integer "
                    "(the sweep's metric is the periodic held-out score)")
    return sw


def trial_config(sw: dict[str, Any], hp: dict[str, Any], randomization: str | None = None) -> dict[str, Any]:
    """The training config of one trial: the base config with the sweep's overrides and ``hp``."""
    from auv_gym.train import default_config_path, load_config

    path = Path(sw["config"]) if "config" in sw else default_config_path(sw["algo"])
    cfg = load_config(path)
    if cfg["algo"] != sw["algo"]:
        raise _fail("config", str(path), f"a config for {cfg['algo']!r}, not {sw['algo']!r}")
    cfg = {**cfg, "config_file": str(path)}
    cfg["hyperparameters"] = {**cfg["hyperparameters"], **sw.get("hyperparameters", {}), **hp}
    cfg["vec"] = {**cfg["vec"], **sw.get("vec", {})}
    cfg["eval"] = {**cfg.get("eval", {}), **sw.get("eval", {})}
    if sw.get("env"):
        cfg["env"] = sw["env"]
    if randomization is not None:
        from auv_gym.randomization import resolve

        cfg["env_kwargs"] = {**cfg.get("env_kwargs", {}), "randomization": resolve(randomization)}
    return cfg


def _param_space(sw: dict[str, Any]) -> dict[str, Any]:
    from ray import tune

    hp: dict[str, Any] = {k: tune.grid_search(v) for k, v in sw["grid"].items()}
    for k, d in sw["distributions"].items():
        kind, args = next(iter(d.items()))
        hp[k] = tune.choice(args) if kind == "choice" else getattr(tune, kind)(*args)
    return {"seed": tune.grid_search(sw["seeds"]), "randomization": tune.grid_search(sw["randomization"]),
            "hp": hp}


#: An off-policy trial's replay buffer in its Tune checkpoints (resumed with it; not exported
#: to ``best/``).
REPLAY_BUFFER = "replay_buffer.pkl"


def _trial(params: dict[str, Any], sweep: dict[str, Any]) -> None:
    """One trial: train, evaluate every ``eval.every_steps`` and report to Tune with a checkpoint."""
    import platform

    import stable_baselines3
    import torch
    from ray import tune
    from stable_baselines3 import PPO, SAC

    from auv_gym.train import build_model, cpu_name, evaluate_into, make_vec_env, save_run

    torch.set_num_threads(max(1, int(sweep["cpus_per_trial"])))
    seed, rz = int(params["seed"]), params["randomization"]
    cfg = trial_config(sweep, dict(params["hp"]), rz)
    config_file = cfg.pop("config_file")
    work = Path(tune.get_context().get_trial_dir()) / "run"
    work.mkdir(parents=True, exist_ok=True)
    vec = cfg["vec"]
    gamma = float(cfg["hyperparameters"].get("gamma", 0.99))
    env_id, env_kwargs = str(cfg["env"]), cfg.get("env_kwargs", {})
    ckpt = tune.get_checkpoint()
    resumed_from = None
    t0 = time.perf_counter()
    (work / REPLAY_BUFFER).unlink(missing_ok=True)
    if ckpt is not None:
        with ckpt.as_directory() as d:
            for f in Path(d).iterdir():
                shutil.copy2(f, work / f.name)
        resumed_from = ckpt.path
        venv = make_vec_env(env_id, int(vec["n_envs"]), seed, env_kwargs, vec, norm_path=work / "vecnormalize.pkl",
                            gamma=gamma)
        model = (PPO if cfg["algo"] == "ppo" else SAC).load(str(work / "model.zip"), env=venv, device="cpu")
        if isinstance(model, SAC) and (work / REPLAY_BUFFER).is_file():
            # SAC goes on with the transitions it had collected, not an empty buffer
            model.load_replay_buffer(str(work / REPLAY_BUFFER))
    else:
        (work / "evaluations.csv").unlink(missing_ok=True)
        venv = make_vec_env(env_id, int(vec["n_envs"]), seed, env_kwargs, vec, gamma=gamma)
        model = build_model(cfg, venv, seed, None)
    every, total = int(cfg["eval"]["every_steps"]), int(sweep["timesteps"])
    while model.num_timesteps < total:
        target = min(total, (model.num_timesteps // every + 1) * every)
        model.learn(total_timesteps=target - model.num_timesteps, reset_num_timesteps=False)
        n = int(model.num_timesteps)
        score = evaluate_into(model, work, cfg, n)
        with tempfile.TemporaryDirectory() as tmp:
            save_run(model, Path(tmp))
            if isinstance(model, SAC):
                model.save_replay_buffer(str(Path(tmp) / REPLAY_BUFFER))
            shutil.copy2(work / "evaluations.csv", Path(tmp) / "evaluations.csv")
            record = {
                "command": f"auv-gym sweep (trial seed {seed}, {params['hp']}, randomization {rz})",
                "algo": cfg["algo"], "env": env_id, "seed": seed, "timesteps": n,
                "wall_time_s": round(time.perf_counter() - t0, 1), "config_file": config_file, "config": cfg,
                "resumed_from": resumed_from,
                "versions": {"python": platform.python_version(), "torch": torch.__version__,
                             "stable_baselines3": stable_baselines3.__version__},
                "hardware": {"cpu": cpu_name(), "torch_threads": torch.get_num_threads()},
            }
            (Path(tmp) / "run.json").write_text(json.dumps(record, indent=1) + "\n")
            tune.report({METRIC: score, "timesteps": n, "resumed": resumed_from is not None},
                        checkpoint=tune.Checkpoint.from_directory(tmp))


def run_sweep(path: Path, out: Path, address: str | None = None, progress: bool = True,
              plots: bool = True) -> dict[str, Any]:
    """Runs (or resumes, if ``out`` holds an interrupted sweep of the same name) a sweep; writes
    the results table, the plot and ``best/``. Returns a summary (the rows and the best trial)."""
    from auv_gym.distributed import require_ray

    sw = load_sweep(path)
    ray = require_ray()
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler

    from auv_gym.distributed.ray_backend import init_ray

    # a checkpoint per evaluation is the point here: no warning about frequent state snapshots
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    exp = out / sw["name"]
    owns = init_ray(address)
    try:
        trainable = tune.with_resources(tune.with_parameters(_trial, sweep=sw), {"cpu": float(sw["cpus_per_trial"])})
        resumed = tune.Tuner.can_restore(str(exp))
        if resumed:
            tuner = tune.Tuner.restore(str(exp), trainable=trainable, resume_unfinished=True, resume_errored=True)
        else:
            every = int(trial_config(sw, {})["eval"]["every_steps"])
            scheduler = None
            if sw["asha"]:
                scheduler = ASHAScheduler(time_attr="training_iteration", max_t=max(1, -(-sw["timesteps"] // every)),
                                          grace_period=int(sw["asha"].get("grace_period", 1)),
                                          reduction_factor=int(sw["asha"].get("reduction_factor", 2)))
            tuner = tune.Tuner(
                trainable, param_space=_param_space(sw),
                tune_config=tune.TuneConfig(metric=METRIC, mode="max", scheduler=scheduler,
                                            num_samples=int(sw["num_samples"]),
                                            trial_dirname_creator=lambda t: f"trial_{t.trial_id}"),
                run_config=tune.RunConfig(name=sw["name"], storage_path=str(out), verbose=1 if progress else 0,
                                          checkpoint_config=tune.CheckpointConfig(num_to_keep=1),
                                          failure_config=tune.FailureConfig(max_failures=2)),
            )
        grid = tuner.fit()
        results = [grid[i] for i in range(len(grid))]
        statuses = {t.trial_id: t.status for t in getattr(getattr(grid, "_experiment_analysis", None), "trials", [])}
        unfinished = [k for k, v in statuses.items() if v != "TERMINATED"]
        short = [r for r in results if (r.metrics or {}).get("timesteps", 0) < sw["timesteps"]]
        if unfinished or (short and not sw["asha"]):
            raise ValueError(f"sweep {sw['name']} stopped before all trials finished ({len(unfinished)} unfinished); "
                             f"run the same command again to resume it from {exp}")
        rows = []
        for r in results:
            if r.error is not None:
                raise ValueError(f"sweep trial {r.path} failed: {str(r.error).strip().splitlines()[-1]}")
            cfg = r.config or {}
            df = r.metrics_dataframe
            last = r.metrics or {}
            rows.append({
                "trial": Path(r.path).name, "seed": cfg.get("seed"), "randomization": cfg.get("randomization"),
                **{f"hp.{k}": v for k, v in (cfg.get("hp") or {}).items()},
                "timesteps": int(last.get("timesteps", 0)), METRIC: float(last.get(METRIC, math.nan)),
                f"best_{METRIC}": float(df[METRIC].max()) if df is not None and METRIC in df else math.nan,
                "curve": [(int(t), float(s)) for t, s in zip(df["timesteps"], df[METRIC], strict=True)]
                if df is not None and METRIC in df else [],
                "resumed": bool(last.get("resumed", False)),
                "checkpoint": r.checkpoint.path if r.checkpoint is not None else None,
            })
        rows.sort(key=lambda x: -x[METRIC] if math.isfinite(x[METRIC]) else math.inf)
        best = rows[0]
        if best["checkpoint"] is None:
            raise ValueError(f"sweep {sw['name']}: the best trial {best['trial']} has no checkpoint")
        best_dir = out / "best"
        if best_dir.exists():
            shutil.rmtree(best_dir)
        shutil.copytree(best["checkpoint"], best_dir, ignore=shutil.ignore_patterns(REPLAY_BUFFER))
        summary = {"name": sw["name"], "resumed": resumed, "best": {k: v for k, v in best.items() if k != "curve"},
                   "rows": rows, "best_agent": str(best_dir / "model.zip")}
        _write(summary, out, plots)
        return summary
    finally:
        if owns:
            ray.shutdown()


def _write(summary: dict[str, Any], out: Path, plots: bool) -> None:
    rows = summary["rows"]
    cols = [c for c in rows[0] if c not in ("curve", "checkpoint")]
    with (out / "results.csv").open("w") as f:
        f.write(",".join(cols) + "\n")
        for r in rows:
            f.write(",".join(f"{r[c]:.6g}" if isinstance(r[c], float) else str(r[c]) for c in cols) + "\n")
    lines = [f"# Sweep {summary['name']}: {len(rows)} trials, ranked by the last {METRIC}", "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c]) for c in cols) + " |")
    lines += ["", f"Best trial: {summary['best']['trial']} -> {summary['best_agent']}"]
    (out / "results.md").write_text("\n".join(lines) + "\n")
    (out / "results.json").write_text(json.dumps(summary, indent=1, default=str) + "\n")
    if plots:
        from auv_gym.plotting import _plt

        plt = _plt()
        fig, ax = plt.subplots(figsize=(7, 4))
        for j, r in enumerate(rows):
            if r["curve"]:
                t, s = zip(*r["curve"], strict=True)
                hp = ", ".join(f"{k[3:]}={r[k]:.3g}" if isinstance(r[k], float) else f"{k[3:]}={r[k]}"
                               for k in r if k.startswith("hp."))
                ax.plot(t, s, "o-", ms=3, color=f"C{j % 10}", label=f"seed {r['seed']} {hp}".strip())
        ax.set_xlabel("timesteps")
        ax.set_ylabel(f"{METRIC} (1 = tuned NFTSM)")
        ax.set_title(f"Sweep {summary['name']}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "sweep.png", dpi=100)
        plt.close(fig)


DESCRIPTION = """\
Run a training sweep on Ray Tune: seeds x hyperparameters x randomisation presets.

Each trial is an 'auv-gym train' run that reports its periodic held-out benchmark
score (heldout_score) to Tune, with a checkpoint. Running the same command again
on the same --out resumes an interrupted sweep. Writes results.csv, results.md,
sweep.png and the best trial's agent as best/ (model.zip, vecnormalize.pkl,
run.json), which 'auv-gym bench --policy OUT/best/model.zip' scores.

A sweep file is TOML with: name, algo (ppo or sac), env, seeds, timesteps,
cpus_per_trial, randomization (a list of presets), [grid] (lists of values),
[distributions] ({uniform|loguniform|randint = [lo, hi]} or {choice = [...]}),
[hyperparameters], [vec], [eval] and [asha] (optional early stopping).

Needs the ray and sb3 extras: pip install 'auv-gym[ray,sb3]'."""

EPILOG = """\
examples:
  auv-gym sweep
  auv-gym sweep my_sweep.toml --out out/my_sweep
  auv-gym sweep --ray-address 127.0.0.1:6379 --out out/sweep_cluster

With no file it runs the shipped example (PPO, 3 seeds x 2 learning rates).
The same command on the same --out again resumes the sweep."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", nargs="?", default=None,
                   help=f"TOML sweep file (default: the shipped example, {EXAMPLE}.toml)")
    p.add_argument("--out", type=Path, default=Path("out/sweep"),
                   help="output folder; run again on the same folder to resume (default out/sweep)")
    p.add_argument("--ray-address", default=None,
                   help="Ray cluster to join; default: a running local instance, else start one on 127.0.0.1")
    p.add_argument("--no-plots", action="store_true", help="skip sweep.png")
    p.add_argument("--no-progress", action="store_true", help="no Tune progress output")


def run(args: argparse.Namespace) -> int:
    path = Path(args.file) if args.file else example_path()
    try:
        summary = run_sweep(path, args.out, address=args.ray_address, progress=not args.no_progress,
                            plots=not args.no_plots)
    except (ValueError, FileNotFoundError) as e:
        print(f"auv-gym sweep: error: {e}", file=sys.stderr)
        return 2
    print((args.out / "results.md").read_text())
    print(f"{'resumed' if summary['resumed'] else 'ran'} sweep {summary['name']}: {len(summary['rows'])} trials; "
          f"best agent {summary['best_agent']} (score it: auv-gym bench --policy {summary['best_agent']})")
    return 0
