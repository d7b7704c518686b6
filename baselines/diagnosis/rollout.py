"""Rollout diagnostics on one scenario: error vs time (mean over episodes), settled body-frame bias
(mean of e_surge/e_sway for t >= 10 s) vs its fluctuation, action statistics and the reward
components the controllers / agents pay.

usage (from the repository root): python baselines/diagnosis/rollout.py SCENARIO PNG RUN_DIR [RUN_DIR ...]
"""
from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from score import spec_for

from auv_gym import _core
from auv_gym._layout import FLAG_NAMES, INFO_NAMES, OBS_DIM, POS_ERROR, TERMINATED, TRUNCATED
from auv_gym.benchmark import get_suite, load_policy
from auv_gym.benchmark.runner import kernel_seed
from auv_gym.config import build_config


def rollout(scn, spec):
    cfg = build_config(**scn.env_kwargs)
    seeds = scn.seeds()
    n = len(seeds)
    k = _core.Kernel(cfg, n, "disabled")
    obs = np.zeros((n, OBS_DIM), np.float32)
    rew = np.zeros(n)
    flags = np.zeros((len(FLAG_NAMES), n), np.bool_)  # column by column, as info (rows: auv_gym._layout)
    info = np.zeros((len(INFO_NAMES), n))
    k.reset_all_cols([kernel_seed(s) for s in seeds], obs, rew, flags, info)
    pol = spec.build(cfg, scn.seed_base)
    es = np.ones(n, np.bool_)
    e_hist, a_hist, o_hist, r_hist = [], [], [], []
    for _ in range(int(k.max_steps)):
        a = np.clip(np.asarray(pol.act(obs.copy(), es.copy())), -1, 1)
        es[:] = False
        k.step_cols(np.ascontiguousarray(a, np.float32), obs, rew, flags, info)
        e_hist.append(info[POS_ERROR].copy())
        a_hist.append(a.copy())
        o_hist.append(obs.copy())
        r_hist.append(rew.copy())
        if (flags[TERMINATED] | flags[TRUNCATED]).any():
            break
    return np.array(e_hist), np.array(a_hist), np.array(o_hist), np.array(r_hist), float(cfg["dt_s"])


def main() -> None:
    scn = get_suite("v0", [sys.argv[1]])[0]
    png = sys.argv[2]
    names = ["nftsm", *[d.rstrip("/") for d in sys.argv[3:]]]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for nm in names:
        spec = load_policy(nm) if nm == "nftsm" else spec_for(nm)
        err, act, obs, rew, dt = rollout(scn, spec)
        t = dt * np.arange(1, len(err) + 1)
        st = t >= 10.0
        es, ew = obs[st, :, 13], obs[st, :, 14]  # body-frame error (vehicle - reference)
        bias = np.sqrt(es.mean(0) ** 2 + ew.mean(0) ** 2)  # per episode |mean error vector|
        fluct = np.sqrt(es.var(0) + ew.var(0))
        da = np.diff(act, axis=0)
        eff = 0.5 * (act ** 2).sum(-1)
        smo = 0.125 * (da ** 2).sum(-1)
        print(f"{spec.name:22s} settled: |e| median {np.median(err[st]):.4f} m, bias(|mean e_body|) "
              f"median {np.median(bias):.4f} m, fluctuation median {np.median(fluct):.4f} m; "
              f"mean e_surge {es.mean():+.4f} e_sway {ew.mean():+.4f}; "
              f"|a_u| {np.abs(act[..., 0]).mean():.3f} |a_r| {np.abs(act[..., 1]).mean():.3f}, "
              f"mean effort term {eff.mean():.4f} smooth term {smo.mean():.4f} (unweighted), "
              f"reward/step {rew.mean():.4f}; frac(|a|>=0.999) {np.mean(np.abs(act) >= 0.999):.3f}")
        ax[0].semilogy(t, np.nanmean(err, 1), label=spec.name)
        ax[1].plot(t, [*np.abs(da[:, 0, 0]).tolist(), 0], lw=0.6, label=f"{spec.name} |Δa_u| ep0")
    ax[0].set_xlabel("t [s]")
    ax[0].set_ylabel("mean |e| [m]")
    ax[0].set_title(scn.name)
    ax[0].legend()
    ax[0].grid(True, which="both", alpha=0.3)
    ax[1].set_xlabel("t [s]")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=90)


if __name__ == "__main__":
    main()
