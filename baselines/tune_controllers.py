"""Tunes the NFTSM and NTSMC gains for the default benchmark setting.

Setting: ``auv_gym/RandomTracking-v0`` with its defaults (control period ``dt_s = 0.05`` s,
limits 80 N / 50 N m, 30 s episodes, random smooth references, random starts and random
constant disturbances), read from the registered config at run time. That is task version 0,
on the legacy numerics: its random references and starts use the platform's ``std`` functions,
so on another C library the search could in principle score candidates differently in the
last bits and pick others. The committed gains are literals (3 significant digits), the same on
every platform; moving the search to the portable numerics would be a new version of the tuned
presets.

Scenarios: TRAINING seeds only. The search scores candidates on ``--train-seeds`` (default
0-255) and reports the winner on held-out *validation* seeds (default 5000-5511), also on the
training side. The paper's cases and the benchmark's evaluation seeds (>= 10000) are never
used here.

Objective (lower is better), from the benchmark's own per-episode metrics
(:func:`auv_gym.benchmark.metrics.episode_metrics` of the episodes that the benchmark runner's
:func:`auv_gym.benchmark.runner.rollout` plays, the one definition of the metrics), averaged over
the episodes:

    J = mean_i e_i + W_SMOOTH * mean_i s_i
    e_i = rms_error_settled_m with settle_s = SETTLE_S: the RMS of the position error
          |p - p_d| over the samples with t >= SETTLE_S  [m]
          (LOST_PENALTY_M = lost_track_m = 5 m instead, if the episode terminated: lost
          track or diverged)
    s_i = (chattering_u_n / tau_u_max + chattering_r_nm / tau_r_max) / (4 (L_i - 1)): the
          mean normalised input variation |a_k - a_(k-1)| / 2 over the episode's L_i - 1
          step pairs and both inputs, in [0, 1] (1 = switching between the limits every step)

``W_SMOOTH = 0.1 m``: switching between the limits at every step costs as much as 0.1 m of
RMS error. Without it the search rewards bang-bang chattering at the 20 Hz control period.

Search (seeded; the same budget of scored candidates for both controllers): ``budget / 5``
candidates drawn log-uniformly in the box :data:`SPACE` (NTSMC has ``alpha1 = alpha2 = 0`` by
definition, SPEC §5, so two dimensions fewer), then CMA-ES (the ``cma`` package, its default
strategy parameters, the box as its bounds) in the box's log coordinates scaled to [0, 1],
started at the best random point with step size 0.2, whole generations up to the budget; the
best candidate scored wins. Every candidate is rounded to 3 significant digits before it is
scored, so the reported gains are exactly the evaluated ones. Exponents ``gamma1 = 7/3``,
``gamma2 = 5/3``, ``u~_e(0) = 0.05`` and the guard ``den_min = 0.01`` stay at the paper's
values; ``g_x = g_y``, ``h_x = h_y`` (the task is rotation-invariant).

Batched: all training episodes run at once in one kernel batch, stepped by one NFTSM/NTSMC
predictor over the observation rows (the benchmark's runner). Episode ``s`` is what
``gym.make(ENV_ID).reset(seed=s)`` plays. The two controllers are tuned in parallel processes
(``--jobs 2``); the result does not depend on it.

The result is version :data:`PRESET_VERSION` of the tuned presets (``gains="tuned"``, also
``gains="tuned_v2"``; see :mod:`auv_gym.controllers`). Version 1 (``gains="tuned_v1"``) came from
the hand-written CMA-ES of this script and an objective computed by the script itself.

Needs the ``tune`` extra (``pip install "auv-gym[tune]"``: the ``cma`` package).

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
from auv_gym.benchmark.metrics import EpisodeMetrics
from auv_gym.benchmark.runner import rollout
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
#: The version of the tuned presets this script writes (bump it when the search, the objective
#: or the setting changes the result; keep the old file as ``auv_gym/data/tuned_gains_v<N>.json``).
PRESET_VERSION = 2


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


def episode_objective(m: EpisodeMetrics, lim_u: float, lim_r: float, lost_penalty_m: float) -> tuple[float, float]:
    """``(e_i, s_i)`` of the objective (module docstring) from one episode's benchmark metrics."""
    e = lost_penalty_m if m.terminated else m.rms_error_settled_m
    pairs = max(m.length_steps - 1, 1)
    s = (m.chattering_u_n / lim_u + m.chattering_r_nm / lim_r) / (4.0 * pairs)
    return e, s


class Evaluator:
    """Scores parameter sets on a fixed list of seeded episodes, all envs in one batch."""

    def __init__(self, seeds: list[int]) -> None:
        if any(s >= EVAL_SEED_MIN for s in seeds):
            raise ValueError(f"tuning must not use evaluation seeds (>= {EVAL_SEED_MIN})")
        self.seeds = seeds
        self.cfg = build_config(**auv_gym.PRESETS[ENV_ID])
        self.lost_penalty_m = float(self.cfg["lost_track_m"])
        self.evaluations = 0

    def __call__(self, kind: str, params: dict[str, float]) -> dict[str, Any]:
        self.evaluations += 1
        n = len(self.seeds)
        policy = CLASSES[kind].from_config(self.cfg, gains=params)

        class _Act:
            @staticmethod
            def act(obs: NDArray[np.float32], episode_start: NDArray[np.bool_]) -> NDArray[np.float32]:
                a, _ = policy.predict(obs, episode_start=episode_start)
                return a

        ro = rollout(self.cfg, self.seeds, _Act(), kind)
        # the benchmark's metrics; the success bound and convergence band do not enter J
        ms = ro.metrics(settle_s=SETTLE_S, eps_m=0.1, success_bound_m=0.5)
        lim = self.cfg["limits"]
        es = np.array([episode_objective(m, lim["tau_u_max_n"], lim["tau_r_max_nm"], self.lost_penalty_m)
                       for m in ms])
        e, s = es[:, 0], es[:, 1]
        st = policy.stats
        return {
            "objective": float(e.mean() + W_SMOOTH * s.mean()),
            "rms_error_m": float(e.mean()),
            "smoothness": float(s.mean()),
            "terminated": int(sum(m.terminated for m in ms)),
            "mean_return": float(ro.returns.mean()),
            "saturated_fraction": float(np.mean([m.saturated_fraction for m in ms])),
            "saturated_u_fraction": st["saturated_u"] / max(st["steps"], 1),
            "saturated_r_fraction": st["saturated_r"] / max(st["steps"], 1),
            "guard_steps": int(st["guard"]),
            "episodes": n,
        }


def search(kind: str, ev: Evaluator, budget: int, seed: int, log: bool) -> dict[str, Any]:
    """Random phase (``budget // 5`` points log-uniform in the box), then CMA-ES (``cma``'s
    default (mu/mu_w, lambda) strategy, bounds [0, 1]) in the box's log coordinates scaled to
    [0, 1], started at the best random point with step size :data:`SIGMA0`, for the whole
    generations that fit in the rest of the budget."""
    import cma  # the tune extra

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
        z = point(np.asarray(y, dtype=np.float64))
        m = ev(kind, to_params(kind, z))
        history.append(m["objective"])
        if m["objective"] < best[0]:
            best = (m["objective"], z, m)
        return float(m["objective"])

    n_random = budget // 5
    ys = rng.uniform(0.0, 1.0, size=(n_random, d))
    js = [score(y) for y in ys]
    mean = ys[int(np.argmin(js))].copy()
    if log:
        print(f"  {kind}: random phase best J = {best[0]:.5f}", file=sys.stderr)
    # cma draws from its own seeded generator (cma seeds numpy's global one with it)
    es = cma.CMAEvolutionStrategy(mean.tolist(), SIGMA0, {
        "bounds": [0.0, 1.0], "seed": int(rng.integers(1, 2**31 - 1)), "verbose": -9, "verb_log": 0,
        "verb_disp": 0, "tolfun": 0.0, "tolflatfitness": 10**9, "tolfunhist": 0.0, "tolx": 0.0,
        "tolstagnation": 10**9,
    })
    gen = 0
    while len(history) + es.popsize <= budget:
        gen += 1
        cand = es.ask()
        es.tell(cand, [score(y) for y in cand])
    if log:
        print(f"  {kind}: CMA-ES {gen} generations of {es.popsize}, best J = {best[0]:.5f}, "
              f"sigma {es.sigma:.4f}", file=sys.stderr)
    trace = np.minimum.accumulate(history)
    return {"point": best[1], "params": to_params(kind, best[1]), "train": best[2], "evaluations": len(history),
            "cma_generations": gen, "cma_popsize": int(es.popsize),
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
        "cma_generations": found["cma_generations"],
        "cma_popsize": found["cma_popsize"],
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
    try:
        import cma
    except ImportError:
        print('the tuner needs the cma package: pip install "auv-gym[tune]"', file=sys.stderr)
        return 2
    result: dict[str, Any] = {
        "version": PRESET_VERSION,
        "command": " ".join(["python baselines/tune_controllers.py", *(sys.argv[1:] if argv is None else argv)]),
        "setting": {"env_id": ENV_ID, "dt_s": cfg["dt_s"], "limits": cfg["limits"],
                    "horizon_s": cfg["horizon_s"], "lost_track_m": cfg["lost_track_m"]},
        "objective": {
            "definition": "J = mean_i e_i + w_smooth * mean_i s_i, from the benchmark's episode metrics "
                          "(auv_gym.benchmark.metrics.episode_metrics): e_i = rms_error_settled_m at settle_s "
                          "(lost_penalty_m if the episode terminated); s_i = (chattering_u_n / tau_u_max + "
                          "chattering_r_nm / tau_r_max) / (4 (length_steps - 1)), the mean |a_k - a_(k-1)| / 2",
            "settle_s": SETTLE_S, "w_smooth_m": W_SMOOTH, "lost_penalty_m": probe.lost_penalty_m,
        },
        "train_seeds": [train[0], train[-1] + 1],
        "validation_seeds": [val[0], val[-1] + 1],
        "evaluation_seeds_reserved": f">= {EVAL_SEED_MIN} (never used for tuning)",
        "search": {"method": "budget/5 log-uniform random samples, then CMA-ES (the cma package, bounds [0, 1]) "
                             "in normalised log coordinates from the best of them (sigma0 0.2), whole "
                             "generations up to the budget",
                   "cma_version": cma.__version__,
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
