"""Diagnostic PPO training that mirrors auv_gym/train.py (same adapter, VecMonitor, VecNormalize,
hyperparameters from a TOML config), plus an optional reward override computed from info.

usage (from the repository root):
  python baselines/diagnosis/train_diag.py --config CFG.toml --timesteps N --seed S --out DIR [--track MODE]
      [--obs-aug] [--body-heading W]
  --track kernel   : the kernel reward unchanged (default)
  --track two:A,B  : replace w_track*exp(-e/s_kernel) by 0.5 exp(-e/A) + 0.5 exp(-e/B)
  --track log:EPS  : replace it by -log(e+EPS) scaled so the range is comparable (/ -log(EPS))
  --track lin      : replace it by 1 - e (m)
The kernel's track_scale_m must be given in the config's [env_kwargs] reward (it is subtracted).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor, VecNormalize

from auv_gym.train import build_model, save_run
from auv_gym.wrappers.sb3 import make_sb3_vec_env


class BodyHeading(VecEnvWrapper):
    """Adds w * (1 + cos(psi - chi_d)) / 2 (body heading vs reference course) from the observation
    (use with reward.w_heading = 0 in the kernel)."""

    def __init__(self, venv, w: float) -> None:
        super().__init__(venv)
        self.w = w

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        obs, rew, dones, infos = self.venv.step_wait()
        o = obs.copy()
        for i in np.flatnonzero(dones):
            o[i] = infos[i]["terminal_observation"]
        c, s, vx, vy = o[:, 2], o[:, 3], o[:, 7], o[:, 8]
        n = np.hypot(vx, vy)
        cosd = np.where(n > 1e-6, (c * vx + s * vy) / np.maximum(n, 1e-6), 0.0)
        return obs, (rew + self.w * 0.5 * (1.0 + cosd)).astype(np.float32), dones, infos


def augment(obs):
    """17-dim observation -> 27: adds the reference velocity, acceleration and jerk in the body
    frame, cos/sin of (reference course - heading), and along/cross-track error in the reference frame."""
    o = np.asarray(obs, dtype=np.float64)
    c, s = o[:, 2], o[:, 3]

    def body(x, y):
        return c * x + s * y, -s * x + c * y

    vbx, vby = body(o[:, 7], o[:, 8])
    abx, aby = body(o[:, 9], o[:, 10])
    jbx, jby = body(o[:, 11], o[:, 12])
    n = np.maximum(np.hypot(o[:, 7], o[:, 8]), 1e-6)
    tx, ty = o[:, 7] / n, o[:, 8] / n
    ex, ey = o[:, 0], o[:, 1]
    extra = np.stack([vbx, vby, abx, aby, jbx, jby, vbx / n, vby / n, tx * ex + ty * ey, tx * ey - ty * ex], 1)
    return np.concatenate([o, extra], 1).astype(np.float32)


class ObsAug(VecEnvWrapper):
    def __init__(self, venv) -> None:
        import gymnasium as gym
        lo = np.full(27, -np.inf, np.float32)
        super().__init__(venv, observation_space=gym.spaces.Box(lo, -lo, dtype=np.float32))

    def reset(self):
        return augment(self.venv.reset())

    def step_wait(self):
        obs, rew, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = augment(infos[i]["terminal_observation"][None])[0]
        return augment(obs), rew, dones, infos


class TrackReward(VecEnvWrapper):
    def __init__(self, venv, mode: str, w_track: float, scale: float) -> None:
        super().__init__(venv)
        self.mode, self.w, self.s = mode, w_track, scale

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        obs, rew, dones, infos = self.venv.step_wait()
        e = np.array([d["pos_error"] for d in infos])
        base = rew.astype(np.float64) - self.w * np.exp(-e / self.s)
        kind, _, arg = self.mode.partition(":")
        if kind == "two":
            a, b = (float(x) for x in arg.split(","))
            tr = 0.5 * np.exp(-e / a) + 0.5 * np.exp(-e / b)
        elif kind == "log":
            eps = float(arg)
            tr = np.log(e + eps) / np.log(eps)  # 1 at e = 0, 0 at e = 1 - eps, negative beyond
        elif kind == "lin":
            tr = 1.0 - e
        else:
            raise ValueError(self.mode)
        return obs, (base + tr).astype(np.float32), dones, infos


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", type=Path, required=True)
    p.add_argument("--timesteps", type=int, required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--track", default="kernel")
    p.add_argument("--obs-aug", action="store_true", help="augment the observation to 27 components (see augment)")
    p.add_argument("--body-heading", type=float, default=0.0, help="weight of the body-heading term")
    a = p.parse_args()
    with a.config.open("rb") as f:
        cfg = tomllib.load(f)
    torch.set_num_threads(1)
    a.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ek = cfg.get("env_kwargs", {})
    venv = make_sb3_vec_env(cfg["env"], num_envs=int(cfg["vec"]["n_envs"]), seed=a.seed, **ek)
    if a.track != "kernel":
        rw = {"w_track": 1.0, "track_scale_m": 1.0, **ek.get("reward", {})}
        venv = TrackReward(venv, a.track, rw["w_track"], rw["track_scale_m"])
    if a.body_heading > 0:
        venv = BodyHeading(venv, a.body_heading)
    if a.obs_aug:
        venv = ObsAug(venv)
    venv = VecMonitor(venv)
    vgamma = float(cfg.get("vec", {}).get("norm_gamma", 0.99))
    venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=vgamma)
    model = build_model(cfg, venv, a.seed, None)
    model.learn(total_timesteps=a.timesteps)
    save_run(model, a.out)
    wall = time.perf_counter() - t0
    rec = {"argv": sys.argv, "config": cfg, "track": a.track, "seed": a.seed, "timesteps": a.timesteps,
           "wall_time_s": round(wall, 1)}
    (a.out / "run.json").write_text(json.dumps(rec, indent=1) + "\n")
    print(f"done {a.out} in {wall:.0f} s")


if __name__ == "__main__":
    main()
