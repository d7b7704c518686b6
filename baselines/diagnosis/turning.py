"""Why every learned agent loses the paper's circle (issue 17): two measurements.

1. ``families``: how far the random smooth training references turn. A member is a straight run
   at speed V along a base direction plus harmonics, and its along-track speed V + X'(t) stays
   at least ``speed_min_m_s`` > 0, so its course never leaves +-90 degrees of the base
   direction: no member turns a full loop. This samples members of each family the arms
   trained on and reports their peak curvature and the largest heading change in any window
   of ``--window`` seconds (the paper's circle, radius 1 m at 1 m/s, turns 6 rad in 6 s).
2. ``circle``: each policy on ``paper_circle`` (validation suite) from the paper's start (at
   rest at the centre) and from a start on the circle at speed. If a policy loses the circle
   even when started on it, the failure is the sustained turn, not the acquisition.

Run from the repository root::

    python baselines/diagnosis/turning.py families
    python baselines/diagnosis/turning.py circle nftsm ppo_wide_v3_seed0 sac_v3_seed0 RUN/model.zip
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from typing import Any

import numpy as np

from auv_gym import _core

#: the families of the arms (baselines/diagnosis/README.md): the default one, arm b1/c2's
#: (ppo_wide.toml) and arm c3's
BASE = {"speed_min_m_s": 0.4, "speed_max_m_s": 1.6, "accel_max_m_s2": 1.0, "curvature_max_1_m": 1.0,
        "num_harmonics": 3, "period_min_s": 15.0, "period_max_s": 90.0, "intensity_min": 0.1}
FAMILIES: dict[str, dict[str, Any]] = {
    "default": dict(_core.default_random_family()),
    "c2 (ppo_wide.toml)": BASE,
    "c3 (curvature 2/m, 1.5 m/s^2)": {**BASE, "accel_max_m_s2": 1.5, "curvature_max_1_m": 2.0},
    "c3 with periods from 5 s": {**BASE, "accel_max_m_s2": 1.5, "curvature_max_1_m": 2.0, "period_min_s": 5.0},
    "curvature 6/m, periods 5-30 s": {**BASE, "accel_max_m_s2": 1.5, "curvature_max_1_m": 6.0,
                                      "period_min_s": 5.0, "period_max_s": 30.0},
}


def _references(family: dict[str, Any], n: int, horizon_s: float, dt: float) -> np.ndarray:
    """``(n, steps, 8)``: the references of ``n`` members (seeds 0..n-1) at ``0, dt, ...``."""
    cfg = _core.default_config()
    cfg["trajectory"] = {"source": "random", "family": family}
    k = _core.Kernel(cfg, n)
    k.reset_all_cols(list(range(n)), np.zeros((n, k.obs_dim), np.float32), np.zeros(n),
                     np.zeros((len(_core.FLAG_NAMES), n), bool), np.zeros((len(_core.INFO_NAMES), n)))
    ts = np.arange(0.0, horizon_s, dt)
    return np.array([[k.reference(i, float(t)) for t in ts] for i in range(n)])


def _spread(x: np.ndarray) -> dict[str, float]:
    return dict(zip(("median", "p90", "max"), np.percentile(x, [50, 90, 100]).tolist(), strict=True))


def families(args: argparse.Namespace) -> dict[str, Any]:
    out: dict[str, Any] = {}
    w = round(args.window / args.dt)
    for name, fam in FAMILIES.items():
        ref = _references(fam, args.members, args.horizon, args.dt)
        vx, vy, ax, ay = ref[..., 2], ref[..., 3], ref[..., 4], ref[..., 5]
        speed = np.hypot(vx, vy)
        kappa = (vx * ay - vy * ax) / speed**3
        turn = kappa * speed * args.dt  # heading change per sample
        window = np.array([np.abs(np.convolve(row, np.ones(w), "valid")).max() for row in turn])
        course = np.unwrap(np.arctan2(vy, vx), axis=1)
        sweep = course.max(axis=1) - course.min(axis=1)
        kmax = np.abs(kappa).max(axis=1)
        out[name] = {"family": fam, "peak_curvature_1_m": _spread(kmax),
                     f"max_turn_in_{args.window:g}_s_rad": _spread(window),
                     "course_sweep_rad": {"max": float(sweep.max())}}
    return out


def circle(args: argparse.Namespace) -> dict[str, Any]:
    from auv_gym.benchmark import get_suite, load_policy
    from auv_gym.benchmark.runner import run_scenario

    scen = get_suite("v0-validation", ["paper_circle"])[0]
    on = {"kind": "fixed", "x_m": 1.0, "y_m": 0.0, "psi_rad": math.pi / 2, "u_m_s": 1.0, "v_m_s": 0.0,
          "r_rad_s": 1.0}
    out: dict[str, Any] = {}
    for pol in args.policies:
        spec = load_policy(pol)
        row = {}
        for start, kw in (("paper_start", scen.env_kwargs), ("on_circle", {**scen.env_kwargs, "init": on})):
            run = run_scenario(replace(scen, env_kwargs=kw), spec, 1)
            m, e = run.metrics[0], run.errors[0]
            row[start] = {"rms_error_m": m.rms_error_m, "rms_error_settled_m": m.rms_error_settled_m,
                          "success": m.success,
                          "error_m_at_s": {f"{t:g}": float(e[round(t / 0.05)]) for t in (2, 5, 10, 15, 19.95)}}
        out[spec.name] = row
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("families")
    f.add_argument("--members", type=int, default=300)
    f.add_argument("--horizon", type=float, default=30.0, help="seconds of each member")
    f.add_argument("--dt", type=float, default=0.1)
    f.add_argument("--window", type=float, default=6.0)
    c = sub.add_parser("circle")
    c.add_argument("policies", nargs="+")
    p.add_argument("--json", help="also write the result here")
    args = p.parse_args(argv)
    res = families(args) if args.cmd == "families" else circle(args)
    text = json.dumps(res, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
