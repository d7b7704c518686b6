"""Tunes the NFTSM and NTSMC gains for the default benchmark setting.

Setting: ``auv_gym/RandomTracking-v0`` with its defaults (control period ``dt_s = 0.05`` s,
limits 80 N / 50 N m, 30 s episodes, random smooth references, random starts and random
constant disturbances), read from the registered config at run time.

Scenarios: TRAINING seeds only. The search scores candidates on ``--train-seeds`` (default
0-255) and reports the winner on held-out *validation* seeds (default 5000-5511), also on the
training side. The paper's cases and the benchmark's evaluation seeds (>= 10000) are never
used here.

Objective (lower is better), per episode ``i`` and averaged over the episodes:

    J = mean_i e_i + W_SMOOTH * mean_i s_i
    e_i = RMS of the position error |p - p_d| over the steps with t >= SETTLE_S  [m]
          (LOST_PENALTY_M = lost_track_m = 5 m instead, if the episode terminated: lost
          track or diverged)
    s_i = mean over the episode's steps of |a_t - a_{t-1}|^2 / 8   (the env's smoothness
          term, in [0, 1]; 1 = switching between the limits every step)

``W_SMOOTH = 0.1 m``: switching between the limits at every step costs as much as 0.1 m of
RMS error. Without it the search rewards bang-bang chattering at the 20 Hz control period.

Search (seeded; the same budget of scored candidates for both controllers, up to one CMA
generation): ``budget / 5`` candidates drawn log-uniformly in the box :data:`SPACE` (NTSMC has
``alpha1 = alpha2 = 0`` by definition, SPEC §5, so two dimensions fewer), then CMA-ES
(Hansen's default strategy parameters) in the box's log coordinates scaled to [0, 1], started
at the best random point with step size 0.2, for the rest of the budget; the best candidate
scored wins. Every
candidate is rounded to 3 significant digits before it is scored, so the reported gains are
exactly the evaluated ones. Exponents ``gamma1 = 7/3``, ``gamma2 = 5/3``, ``u~_e(0) = 0.05``
and the guard ``den_min = 0.01`` stay at the paper's values; ``g_x = g_y``, ``h_x = h_y``
(the task is rotation-invariant).

Batched: all training episodes run at once, a ``_core.Kernel`` of n envs stepped by one
NFTSM/NTSMC predictor over the n observation rows (two Rust calls per control step). The two
controllers are tuned in parallel processes (``--jobs 2``); the result does not depend on it.

Usage (the committed ``baselines/results/tuned_gains.json`` and its package copy
``auv_gym/data/tuned_gains.json`` come from the default command)::

    python baselines/tune_controllers.py
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import auv_gym
from auv_gym import _core
from auv_gym._layout import FLAG_NAMES, INFO_NAMES, OBS_DIM, POS_ERROR, TERMINATED
from auv_gym.config import build_config
from auv_gym.controllers import NFTSM, NTSMC, SlidingModeController, controller_params

ENV_ID = "auv_gym/RandomTracking-v0"
SETTLE_S = 5.0
W_SMOOTH = 0.1
EVAL_SEED_MIN = 10_000

#: Search box (log-uniform), shared names map onto the ControllerParams fields.
SPACE: dict[str, tuple[float, float]] = {
    "g": (0.1, 4.0),  # g_x = g_y [m/s]
    "h": (0.1, 5.0),  # h_x = h_y [1/s]
    "alpha1": (0.02, 5.0),
    "alpha2": (0.02, 5.0),
    "beta1": (0.1, 10.0),
    "beta2": (0.1, 10.0),
    "k1": (0.01, 100.0),
    "k2": (0.01, 100.0),
    "l1": (0.01, 100.0),
    "l2": (0.01, 100.0),
    "phi": (0.002, 3.0),
}
CLASSES: dict[str, type[SlidingModeController]] = {"nftsm": NFTSM, "ntsmc": NTSMC}
SIGMA0 = 0.2


def dims(kind: str) -> list[str]:
    return [k for k in SPACE if not (kind == "ntsmc" and k.startswith("alpha"))]


def round_sig(x: float, sig: int = 3) -> float:
    if x == 0 or not math.isfinite(x):
        return x
    return float(f"{x:.{sig - 1}e}")


def to_params(kind: str, z: dict[str, float]) -> dict[str, float]:
    """Search point -> full ControllerParams dict (paper values for the fixed fields)."""
    p = controller_params(kind, "paper_case1")
    for k, v in z.items():
        if k == "g":
            p["g_x"] = p["g_y"] = v
        elif k == "h":
            p["h_x"] = p["h_y"] = v
        else:
            p[k] = v
    return p


class Evaluator:
    """Scores parameter sets on a fixed list of seeded episodes, all envs in one batch."""

    def __init__(self, seeds: list[int]) -> None:
        if any(s >= EVAL_SEED_MIN for s in seeds):
            raise ValueError(f"tuning must not use evaluation seeds (>= {EVAL_SEED_MIN})")
        self.seeds = seeds
        self.cfg = build_config(**auv_gym.PRESETS[ENV_ID])
        self.lost_penalty_m = float(self.cfg["lost_track_m"])
        n = len(seeds)
        self.kernel = _core.Kernel(self.cfg, n, "disabled")
        self.obs = np.zeros((n, OBS_DIM), dtype=np.float32)
        self.rew = np.zeros(n, dtype=np.float64)
        # flags and infos column by column (the kernel's layout, its rows by name: auv_gym._layout)
        self.flags = np.zeros((len(FLAG_NAMES), n), dtype=np.bool_)
        self.info = np.zeros((len(INFO_NAMES), n), dtype=np.float64)
        self.evaluations = 0

    def __call__(self, kind: str, params: dict[str, float]) -> dict[str, Any]:
        self.evaluations += 1
        n = len(self.seeds)
        policy = CLASSES[kind].from_config(self.cfg, gains=params)
        k = self.kernel
        k.reset_all_cols(self.seeds, self.obs, self.rew, self.flags, self.info)
        dt = float(self.cfg["dt_s"])
        done = np.zeros(n, dtype=bool)
        terminated = np.zeros(n, dtype=bool)
        sq = np.zeros(n)
        cnt = np.zeros(n)
        smooth = np.zeros(n)
        steps = np.zeros(n)
        ret = np.zeros(n)
        prev = np.zeros((n, 2), dtype=np.float64)
        start = np.ones(n, dtype=bool)
        for step in range(k.max_steps):
            a, _ = policy.predict(self.obs, episode_start=start)
            start[:] = False
            k.step_cols(a, self.obs, self.rew, self.flags, self.info)
            live = ~done
            a64 = a.astype(np.float64)
            smooth[live] += ((a64 - prev) ** 2).sum(axis=1)[live] / 8.0
            prev = a64
            steps[live] += 1
            ret[live] += self.rew[live]
            if (step + 1) * dt >= SETTLE_S - 1e-9:
                sq[live] += self.info[POS_ERROR, live] ** 2
                cnt[live] += 1
            term = self.flags[TERMINATED]
            terminated |= live & term
            done |= term
        e = np.where(terminated, self.lost_penalty_m, np.sqrt(sq / np.maximum(cnt, 1)))
        s = smooth / np.maximum(steps, 1)
        st = policy.stats
        return {
            "objective": float(e.mean() + W_SMOOTH * s.mean()),
            "rms_error_m": float(e.mean()),
            "smoothness": float(s.mean()),
            "terminated": int(terminated.sum()),
            "mean_return": float(ret.mean()),
            "saturated_fraction": float(policy.saturated_fraction),
            "saturated_u_fraction": st["saturated_u"] / max(st["steps"], 1),
            "saturated_r_fraction": st["saturated_r"] / max(st["steps"], 1),
            "guard_steps": int(st["guard"]),
            "episodes": n,
        }


def search(kind: str, ev: Evaluator, budget: int, seed: int, log: bool) -> dict[str, Any]:
    """Random phase (``budget // 5`` points log-uniform in the box), then CMA-ES (Hansen's
    (mu/mu_w, lambda) with rank-one and rank-mu updates) in the box's log coordinates scaled to
    [0, 1], started at the best random point with step size :data:`SIGMA0`, for the rest of
    the budget. Points outside the box are scored at their projection onto it, ranked with a
    small penalty on the distance."""
    rng = np.random.default_rng([seed, 0 if kind == "nftsm" else 1])
    names = dims(kind)
    d = len(names)
    lo = np.log(np.array([SPACE[k][0] for k in names]))
    hi = np.log(np.array([SPACE[k][1] for k in names]))

    def point(y: NDArray[np.float64]) -> dict[str, float]:
        x = np.exp(lo + np.clip(y, 0.0, 1.0) * (hi - lo))
        return {k: round_sig(float(v)) for k, v in zip(names, x, strict=True)}

    history: list[float] = []
    best: tuple[float, dict[str, float], dict[str, Any]] = (math.inf, {}, {})

    def score(y: NDArray[np.float64]) -> float:
        nonlocal best
        z = point(y)
        m = ev(kind, to_params(kind, z))
        history.append(m["objective"])
        if m["objective"] < best[0]:
            best = (m["objective"], z, m)
        return float(m["objective"] + 1e-2 * np.sum((y - np.clip(y, 0.0, 1.0)) ** 2))

    n_random = budget // 5
    ys = rng.uniform(0.0, 1.0, size=(n_random, d))
    js = [score(y) for y in ys]
    mean = ys[int(np.argmin(js))].copy()
    if log:
        print(f"  {kind}: random phase best J = {best[0]:.5f}", file=sys.stderr)
    # CMA-ES, default strategy parameters (Hansen 2016, "The CMA Evolution Strategy: A Tutorial")
    lam = 4 + int(3 * math.log(d))
    mu = lam // 2
    w = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
    w /= w.sum()
    mueff = 1.0 / np.sum(w**2)
    cc = (4 + mueff / d) / (d + 4 + 2 * mueff / d)
    cs = (mueff + 2) / (d + mueff + 5)
    c1 = 2 / ((d + 1.3) ** 2 + mueff)
    cmu = min(1 - c1, 2 * (mueff - 2 + 1 / mueff) / ((d + 2) ** 2 + mueff))
    damps = 1 + 2 * max(0.0, math.sqrt((mueff - 1) / (d + 1)) - 1) + cs
    chin = math.sqrt(d) * (1 - 1 / (4 * d) + 1 / (21 * d * d))
    sigma = SIGMA0
    pc = np.zeros(d)
    ps = np.zeros(d)
    b_mat = np.eye(d)
    diag = np.ones(d)
    cov = np.eye(d)
    gen = 0
    while len(history) + lam <= budget:
        gen += 1
        zs = rng.standard_normal((lam, d))
        steps = zs @ (b_mat * diag).T
        cand = mean + sigma * steps
        fit = np.array([score(y) for y in cand])
        order = np.argsort(fit, kind="stable")[:mu]
        old = mean
        mean = w @ cand[order]
        inv_sqrt = b_mat @ np.diag(1 / diag) @ b_mat.T
        ps = (1 - cs) * ps + math.sqrt(cs * (2 - cs) * mueff) * inv_sqrt @ (mean - old) / sigma
        hsig = float(np.linalg.norm(ps) / math.sqrt(1 - (1 - cs) ** (2 * gen)) / chin < 1.4 + 2 / (d + 1))
        pc = (1 - cc) * pc + hsig * math.sqrt(cc * (2 - cc) * mueff) * (mean - old) / sigma
        art = (cand[order] - old) / sigma
        cov = ((1 - c1 - cmu) * cov + c1 * (np.outer(pc, pc) + (1 - hsig) * cc * (2 - cc) * cov)
               + cmu * (art.T * w) @ art)
        sigma *= math.exp((cs / damps) * (np.linalg.norm(ps) / chin - 1))
        sigma = min(sigma, 1.0)
        cov = np.triu(cov) + np.triu(cov, 1).T
        ev_vals, b_mat = np.linalg.eigh(cov)
        diag = np.sqrt(np.maximum(ev_vals, 1e-20))
    if log:
        print(f"  {kind}: CMA-ES {gen} generations of {lam}, best J = {best[0]:.5f}, sigma {sigma:.4f}",
              file=sys.stderr)
    trace = np.minimum.accumulate(history)
    return {"point": best[1], "params": to_params(kind, best[1]), "train": best[2], "evaluations": len(history),
            "history_best": [float(x) for x in trace[:: max(1, len(trace) // 20)]]}


def tune_one(kind: str, budget: int, seed: int, train: list[int], val: list[int], log: bool) -> dict[str, Any]:
    """Search for one controller, then score the winner and the paper sets (train, validation)."""
    ev_train, ev_val = Evaluator(train), Evaluator(val)
    if log:
        print(f"tuning {kind} ({len(dims(kind))} dims, budget {budget}) ...", file=sys.stderr)
    found = search(kind, ev_train, budget, seed, log)
    entry: dict[str, Any] = {
        "params": found["params"],
        "search_point": found["point"],
        "candidates_scored": found["evaluations"],
        "train": found["train"],
        "validation": ev_val(kind, found["params"]),
        "search_best_objective_trace": found["history_best"],
    }
    for name in ("paper_case1", "paper_case2"):
        p = controller_params(kind, name)
        entry[name] = {"train": ev_train(kind, p), "validation": ev_val(kind, p)}
    return entry


def seed_range(s: str) -> list[int]:
    a, b = (int(x) for x in s.split(":"))
    return list(range(a, b))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=int, default=1200, help="scored candidates per controller (default 1200)")
    ap.add_argument("--jobs", type=int, default=2, help="processes (one controller each; default 2)")
    ap.add_argument("--seed", type=int, default=0, help="search seed (default 0)")
    ap.add_argument("--train-seeds", default="0:256", help="episode seeds a:b for the search (default 0:256)")
    ap.add_argument("--validation-seeds", default="5000:5512", help="held-out training-side seeds (default 5000:5512)")
    ap.add_argument("--out", default="baselines/results/tuned_gains.json")
    ap.add_argument("--package-copy", default="auv_gym/data/tuned_gains.json",
                    help="where auv_gym.controllers reads the tuned sets ('' to skip)")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    train, val = seed_range(args.train_seeds), seed_range(args.validation_seeds)
    if set(train) & set(val):
        raise ValueError("training and validation seeds overlap")
    probe = Evaluator(train[:1])
    cfg = probe.cfg
    result: dict[str, Any] = {
        "command": " ".join(["python baselines/tune_controllers.py", *(sys.argv[1:] if argv is None else argv)]),
        "setting": {"env_id": ENV_ID, "dt_s": cfg["dt_s"], "limits": cfg["limits"],
                    "horizon_s": cfg["horizon_s"], "lost_track_m": cfg["lost_track_m"]},
        "objective": {
            "definition": "J = mean_i e_i + w_smooth * mean_i s_i; e_i = RMS |p - p_d| over t >= settle_s "
                          "(lost_penalty_m if the episode terminated); s_i = mean |a_t - a_(t-1)|^2 / 8",
            "settle_s": SETTLE_S, "w_smooth_m": W_SMOOTH, "lost_penalty_m": probe.lost_penalty_m,
        },
        "train_seeds": [train[0], train[-1] + 1],
        "validation_seeds": [val[0], val[-1] + 1],
        "evaluation_seeds_reserved": f">= {EVAL_SEED_MIN} (never used for tuning)",
        "search": {"method": "budget/5 log-uniform random samples, then CMA-ES in normalised log "
                             "coordinates from the best of them (sigma0 0.2) for the rest of the budget",
                   "seed": args.seed, "budget_per_controller": args.budget, "space": SPACE,
                   "rounding": "3 significant digits",
                   "fixed": {"gamma1": 7 / 3, "gamma2": 5 / 3, "ue_int0": 0.05, "den_min": 0.01}},
    }
    jobs = [("nftsm", args.budget, args.seed, train, val, not args.quiet),
            ("ntsmc", args.budget, args.seed, train, val, not args.quiet)]
    if args.jobs > 1:
        with ProcessPoolExecutor(max_workers=min(args.jobs, 2)) as pool:
            entries = list(pool.map(tune_one, *zip(*jobs, strict=True)))
    else:
        entries = [tune_one(*j) for j in jobs]
    for (kind, *_), entry in zip(jobs, entries, strict=True):
        result[kind] = entry
    wall = time.perf_counter() - t0
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({**result, "wall_time_s": round(wall, 1)}, indent=2) + "\n", encoding="utf-8")
    if args.package_copy:
        pkg = Path(args.package_copy)
        pkg.parent.mkdir(parents=True, exist_ok=True)
        slim = {k: v for k, v in result.items() if k not in ("nftsm", "ntsmc")}
        for kind in ("nftsm", "ntsmc"):
            e = result[kind]
            slim[kind] = {"params": e["params"], "train": e["train"], "validation": e["validation"],
                          "paper_case1": e["paper_case1"]}
        pkg.write_text(json.dumps(slim, indent=2) + "\n", encoding="utf-8")
    if not args.quiet:
        for kind in ("nftsm", "ntsmc"):
            e = result[kind]
            for name, m in (("tuned", e["validation"]), ("paper_case1", e["paper_case1"]["validation"]),
                            ("paper_case2", e["paper_case2"]["validation"])):
                print(f"{kind} {name:12s} validation J {m['objective']:.4f}  rms {m['rms_error_m']:.4f} m  "
                      f"smooth {m['smoothness']:.4f}  sat {m['saturated_fraction']:.3f}  "
                      f"terminated {m['terminated']}  return {m['mean_return']:.1f}")
        print(f"2 x {args.budget} candidates in {wall:.1f} s ({args.jobs} processes) -> {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
