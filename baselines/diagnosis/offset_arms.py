"""Issue 17 arms: what a PPO policy needs to remove its steady tracking offset.

A prototype, in Python over the -v2 ids, of the candidates before any of them becomes a task
version: the observation gets an integral of the body-frame position error with anti-windup
and the error one step ago (``--obs-int``), and the reward a sharper second tracking term
(``--fine W,S`` adds ``W exp(-|e| / S)``). Each arm trains PPO like ``auv-gym train`` (the SB3
adapter, VecMonitor, VecNormalize, ``build_model``) and is scored on validation seeds (the
suite's scenarios with seeds below 10 000, :func:`validation_suite`), never on the evaluation
suite.

usage (from the repository root):
  python baselines/diagnosis/offset_arms.py train --config CFG.toml --timesteps N --seed S --out DIR
      [--obs-int] [--fine W,S] [--torch-threads K]
  python baselines/diagnosis/offset_arms.py score OUT.json RUN_DIR [RUN_DIR ...]
"""
from __future__ import annotations

import argparse
import json
import pickle
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

#: observation columns of the -v1/-v2 layout
E_SURGE, E_SWAY = 13, 14
#: integral clamp [m s] and the error beyond which the integral does not grow [m]
I_MAX, E_ON = 2.0, 1.0
DT = 0.05


class IntState:
    """Per-env integral of the body-frame error (conditional integration with a clamp) and the
    previous error: 4 extra observation columns."""

    def __init__(self, n: int) -> None:
        self.i = np.zeros((n, 2))
        self.prev = np.zeros((n, 2))

    def reset(self, mask: np.ndarray, obs: np.ndarray) -> None:
        self.i[mask] = 0.0
        self.prev[mask] = obs[mask][:, [E_SURGE, E_SWAY]]

    def advance(self, obs: np.ndarray) -> np.ndarray:
        """Features after a step whose new observation is ``obs``; returns obs + 4 columns."""
        e = obs[:, [E_SURGE, E_SWAY]].astype(np.float64)
        near = np.hypot(e[:, 0], e[:, 1]) <= E_ON
        self.i = np.where(near[:, None], np.clip(self.i + DT * e, -I_MAX, I_MAX), self.i)
        out = np.concatenate([obs, self.i, self.prev], 1).astype(np.float32)
        self.prev = e
        return out

    def current(self, obs: np.ndarray) -> np.ndarray:
        return np.concatenate([obs, self.i, self.prev], 1).astype(np.float32)


def wrap_int(venv: Any) -> Any:
    import gymnasium as gym
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class ObsInt(VecEnvWrapper):  # type: ignore[misc]
        def __init__(self, v: Any) -> None:
            d = v.observation_space.shape[0] + 4
            lo = np.full(d, -np.inf, np.float32)
            super().__init__(v, observation_space=gym.spaces.Box(lo, -lo, dtype=np.float32))
            self.st = IntState(v.num_envs)

        def reset(self) -> np.ndarray:
            obs = self.venv.reset()
            self.st.reset(np.ones(len(obs), bool), obs)
            return self.st.current(obs)

        def step_wait(self) -> Any:
            obs, rew, dones, infos = self.venv.step_wait()
            o = obs.copy()
            for i in np.flatnonzero(dones):
                o[i] = infos[i]["terminal_observation"]
            feat = self.st.advance(o)
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = feat[i]
            self.st.reset(dones.astype(bool), obs)
            return self.st.current(obs), rew, dones, infos

    return ObsInt(venv)


def wrap_fine(venv: Any, w: float, s: float) -> Any:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class Fine(VecEnvWrapper):  # type: ignore[misc]
        def reset(self) -> np.ndarray:
            return self.venv.reset()

        def step_wait(self) -> Any:
            obs, rew, dones, infos = self.venv.step_wait()
            e = np.array([d["pos_error"] for d in infos])
            return obs, (rew + w * np.exp(-e / s)).astype(np.float32), dones, infos

    return Fine(venv)


def train(a: argparse.Namespace) -> None:
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    from auv_gym.train import build_model, save_run
    from auv_gym.wrappers.sb3 import make_sb3_vec_env

    with a.config.open("rb") as f:
        cfg = tomllib.load(f)
    cfg.pop("eval", None)
    torch.set_num_threads(a.torch_threads)
    a.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    venv = make_sb3_vec_env(cfg["env"], num_envs=int(cfg["vec"]["n_envs"]), seed=a.seed, **cfg.get("env_kwargs", {}))
    if a.fine:
        w, s = (float(x) for x in a.fine.split(","))
        venv = wrap_fine(venv, w, s)
    if a.obs_int:
        venv = wrap_int(venv)
    gamma = float(cfg["hyperparameters"].get("gamma", 0.99))
    venv = VecNormalize(venv, norm_obs=True, norm_reward=bool(cfg["vec"].get("normalize_reward", True)),
                        clip_obs=10.0, gamma=gamma)
    model = build_model(cfg, venv, a.seed, None)
    curve: list[tuple[int, float, float]] = []

    from stable_baselines3.common.callbacks import BaseCallback

    class Curve(BaseCallback):  # type: ignore[misc]
        def _on_rollout_end(self) -> None:
            buf = self.model.ep_info_buffer
            if buf:
                curve.append((int(self.num_timesteps), time.perf_counter() - t0,
                              float(np.mean([x["r"] for x in buf]))))

        def _on_step(self) -> bool:
            return True

    model.learn(total_timesteps=a.timesteps, callback=Curve(), progress_bar=False)
    save_run(model, a.out)
    rec = {"argv": sys.argv[1:], "config": cfg, "seed": a.seed, "timesteps": int(model.num_timesteps),
           "wall_time_s": round(time.perf_counter() - t0, 1), "torch_threads": a.torch_threads,
           "obs_int": a.obs_int, "fine": a.fine, "train_return_curve": curve}
    (a.out / "run.json").write_text(json.dumps(rec, indent=1))
    print(f"{a.out}: {rec['wall_time_s']} s")


def validation_suite() -> list[Any]:
    """Suite v0's scenarios on validation seeds (``v0-validation``: seeds below 10 000)."""
    from auv_gym.benchmark.suite import get_suite

    return get_suite("v0-validation")


def spec_for(d: str) -> Any:
    from stable_baselines3 import PPO, SAC

    from auv_gym.benchmark.policies import PolicySpec, _Predictor

    rec = json.loads((Path(d) / "run.json").read_text())
    obs_int = bool(rec.get("obs_int"))
    algo = SAC if rec.get("config", {}).get("algo") == "sac" else PPO

    def build(config: Any, seed: Any) -> Any:
        model = algo.load(f"{d}/model.zip", device="cpu")
        with open(f"{d}/vecnormalize.pkl", "rb") as f:
            vn = pickle.load(f)
        vn.training = False
        if not obs_int:
            return _Predictor(model, lambda o: np.asarray(vn.normalize_obs(o), dtype=np.float32))
        st: dict[str, IntState] = {}

        class P:
            obs_dim = 27

            def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
                if "s" not in st or len(st["s"].i) != len(obs):
                    st["s"] = IntState(len(obs))
                s = st["s"]
                if episode_start.all():
                    s.reset(episode_start, obs)
                    x = s.current(obs)
                else:
                    x = s.advance(obs)
                a, _ = model.predict(np.asarray(vn.normalize_obs(x), dtype=np.float32), deterministic=True)
                return np.asarray(a, dtype=np.float64)

        return P()

    return PolicySpec(Path(d).name, build, "sb3")


def score(out: str, dirs: list[str]) -> None:
    from auv_gym.benchmark.policies import load_policy
    from auv_gym.benchmark.runner import run_scenario, score_runs

    suite = validation_suite()
    specs = [load_policy("nftsm")] + [spec_for(d.rstrip("/")) for d in dirs]
    t0 = time.perf_counter()
    runs = {(p.name, s.name): run_scenario(s, p) for p in specs for s in suite}
    names = [p.name for p in specs]
    scen = [s.name for s in suite]
    scores = score_runs(runs, specs[0].name, names, scen)
    rows: dict[str, Any] = {}
    for p in specs:
        per = {}
        for s in suite:
            ms = runs[(p.name, s.name)].metrics
            per[s.name] = {"score": scores[p.name]["scenarios"][s.name]["score"],
                           "success": float(np.mean([m.success for m in ms])),
                           "rms_settled_median": float(np.median([m.rms_error_settled_m for m in ms]))}
        rows[p.name] = {"score": scores[p.name]["suite_score"],
                        "ci": [scores[p.name]["ci_low"], scores[p.name]["ci_high"]],
                        "success": float(np.mean([v["success"] for v in per.values()])),
                        "rms_settled_median_indist": float(np.median(
                            [per[k]["rms_settled_median"] for k in ("random_calm", "random_disturbed")])),
                        "scenarios": per}
    Path(out).write_text(json.dumps(rows, indent=1))
    print(f"scored in {time.perf_counter() - t0:.0f} s")
    for name, r in rows.items():
        sc = r["scenarios"]
        print(f"{name:24s} score {r['score']:.3f} succ {r['success']:.2f} settled(indist) "
              f"{100 * r['rms_settled_median_indist']:.1f} cm  paper_circle {sc['paper_circle']['score']:.2f} "
              f"random_fast {sc['random_fast']['score']:.2f}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train")
    t.add_argument("--config", type=Path, required=True)
    t.add_argument("--timesteps", type=int, required=True)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--out", type=Path, required=True)
    t.add_argument("--obs-int", action="store_true")
    t.add_argument("--fine", default="")
    t.add_argument("--torch-threads", type=int, default=1)
    s = sub.add_parser("score")
    s.add_argument("out")
    s.add_argument("dirs", nargs="+")
    a = p.parse_args()
    if a.cmd == "train":
        train(a)
    else:
        score(a.out, a.dirs)


if __name__ == "__main__":
    main()
