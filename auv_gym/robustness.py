"""``auv-gym robustness``: how a policy's tracking degrades as conditions drift from nominal.

A sweep varies one or two *factors* over a grid. At each grid point it builds an evaluation
scenario (random training-family references on evaluation seeds, random starts, 30 s) with the
factor applied, scores every policy with the benchmark's metrics and seeds, and writes tables
and plots: score, success rate and RMS error against the factor with 95% CIs, and heat-maps for
two factors. The controllers always use the nominal model; only the simulated plant changes.

Factors (``name=lo:hi:n`` on the command line):

- ``disturbance``: scale of the paper's constant disturbance (``d_u = 0.7 s, d_r = 0.45 s``);
- ``damping_scale``: all three damping coefficients ``Xu, Yv, Nr`` scaled by the factor;
- ``mass_scale``: ``m``, ``Iz`` and the added masses scaled by the factor;
- ``added_mass_scale``: only the added masses ``Xu_dot, Yv_dot, Nr_dot`` scaled;
- ``current_speed``: an ocean current of that speed [m/s], its direction drawn per episode;
- ``noise_scale``: measurement noise, a multiple of the ``"dr"`` preset's (position 0.02 m,
  heading 0.01 rad, velocities 0.01 m/s, yaw rate 0.005 rad/s);
- ``delay_steps``: an input delay of that many control periods (integers);
- ``lag_tau_s``: a first-order actuator lag with that time constant [s].

``--randomization`` (a preset or a .json/.toml file) sets a base randomisation at every grid
point; a factor replaces the part it varies.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from auv_gym.cli import TRUST, UsageError, backend_context, check_out_dir, int_in, load_policies
from auv_gym.config import PARAMS_PRESETS

__all__ = ["FACTORS", "Factor", "parse_factor", "sweep"]

EVAL_SEED_BASE = 50_000


def _disturbance(kw: dict[str, Any], x: float) -> None:
    kw["disturbance"] = {"kind": "constant", "d_u": 0.7 * x, "d_v": 0.0, "d_r": 0.45 * x}


def _scale(keys: Sequence[str]) -> Callable[[dict[str, Any], float], None]:
    def apply(kw: dict[str, Any], x: float) -> None:
        p = dict(kw.get("params", PARAMS_PRESETS["paper"]))
        for k in keys:
            p[k] = PARAMS_PRESETS["paper"][k] * x
        kw["params"] = p

    return apply


def _rz(kw: dict[str, Any]) -> dict[str, Any]:
    rz: dict[str, Any] = dict(kw.get("randomization") or {})
    kw["randomization"] = rz
    return rz


def _current(kw: dict[str, Any], x: float) -> None:
    _rz(kw)["current"] = {"kind": "random", "speed_m_s": [x, x], "direction_rad": [-math.pi, math.pi]}


_DR_NOISE = {"pos_std_m": 0.02, "heading_std_rad": 0.01, "vel_std_m_s": 0.01, "yaw_rate_std_rad_s": 0.005}


def _noise(kw: dict[str, Any], x: float) -> None:
    _rz(kw)["obs_noise"] = {k: v * x for k, v in _DR_NOISE.items()}


def _delay(kw: dict[str, Any], x: float) -> None:
    if x != round(x):
        raise ValueError(f"invalid delay_steps = {x}: must be a whole number of control periods")
    rz = _rz(kw)
    rz["actuator"] = {**dict(rz.get("actuator") or {"lag_tau_s": 0.0}), "delay_steps": round(x)}


def _lag(kw: dict[str, Any], x: float) -> None:
    rz = _rz(kw)
    rz["actuator"] = {"delay_steps": 0, **dict(rz.get("actuator") or {}), "lag_tau_s": x}


#: name -> (how it modifies the scenario keyword arguments, nominal value, description)
FACTORS: dict[str, tuple[Callable[[dict[str, Any], float], None], float, str]] = {
    "disturbance": (_disturbance, 0.0, "scale of the paper disturbance (d_u 0.7, d_r 0.45)"),
    "damping_scale": (_scale(["xu_kg_s", "yv_kg_s", "nr_kgm2_s"]), 1.0, "plant damping / nominal"),
    "mass_scale": (_scale(["m_kg", "iz_kgm2", "xu_dot_kg", "yv_dot_kg", "nr_dot_kgm2"]), 1.0,
                   "plant mass and inertia / nominal"),
    "added_mass_scale": (_scale(["xu_dot_kg", "yv_dot_kg", "nr_dot_kgm2"]), 1.0, "plant added mass / nominal"),
    "current_speed": (_current, 0.0, "ocean current speed [m/s], direction random per episode"),
    "noise_scale": (_noise, 0.0, "measurement noise / the dr preset's (0.02 m, 0.01 rad, 0.01 m/s, 0.005 rad/s)"),
    "delay_steps": (_delay, 0.0, "input delay [control periods of 0.05 s]"),
    "lag_tau_s": (_lag, 0.0, "actuator first-order lag time constant [s]"),
}


@dataclass(frozen=True)
class Factor:
    """A factor and its grid."""

    name: str
    values: tuple[float, ...]


def parse_factor(text: str) -> Factor:
    """``name=lo:hi:n`` (a linear grid) or ``name=v1,v2,...``.

    Raises:
        ValueError: unknown factor name or malformed grid.
    """
    name, sep, grid = text.partition("=")
    name = name.strip()
    if name not in FACTORS:
        raise ValueError(f"unknown factor {name!r}; available: {sorted(FACTORS)}")
    if not sep:
        raise ValueError(f"factor {text!r}: expected name=lo:hi:n or name=v1,v2,...")
    try:
        if ":" in grid:
            lo, hi, n = grid.split(":")
            count = int(n)
            if count < 1 or count > 100:
                raise ValueError(f"grid size n = {count} must be in [1, 100]")
            values = tuple(float(v) for v in np.linspace(float(lo), float(hi), count))
        else:
            values = tuple(float(v) for v in grid.split(","))
    except ValueError as e:
        raise ValueError(f"factor {text!r}: {e}") from e
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"factor {text!r}: values must be finite")
    return Factor(name, values)


def _base_kwargs() -> dict[str, Any]:
    # the portable numerics, as the default benchmark suite (v1): no draw depends on the C library
    return {"trajectory": "random", "init": "random", "disturbance": "none", "horizon_s": 30.0,
            "numerics": "portable"}


def sweep(policies: Sequence[str], factors: Sequence[Factor], episodes: int = 8,
          progress: bool = True, randomization: str | dict[str, Any] | None = None,
          backend: Any = None) -> dict[str, Any]:
    """Scores ``policies`` at every grid point (``randomization``: a base randomisation at
    every point, see the module docs). ``backend``: ``None`` runs here; a
    :class:`~auv_gym.distributed.ray_backend.RayBackend` runs the episodes as Ray tasks
    (bit-identical results). Returns plain data (JSON-serialisable)."""
    from auv_gym.benchmark import load_policy
    from auv_gym.benchmark.metrics import aggregate
    from auv_gym.benchmark.runner import run_scenario
    from auv_gym.benchmark.suite import Scenario
    from auv_gym.randomization import resolve

    if not 1 <= len(factors) <= 2:
        raise ValueError(f"give one or two factors, got {len(factors)}")
    base_rz = resolve(randomization) if randomization is not None else None
    for f in factors:
        for x in f.values:  # reject a bad grid before any run
            FACTORS[f.name][0](_base_kwargs(), x)
    specs = [load_policy(p) for p in policies]
    ref = load_policy("nftsm")
    grids = [f.values for f in factors]
    points = [(a,) for a in grids[0]] if len(grids) == 1 else [(a, b) for a in grids[0] for b in grids[1]]
    # nominal-condition reference error for the normalised score
    nominal = {f.name: FACTORS[f.name][1] for f in factors}
    jobs = [(pt, s) for pt in [*points, tuple(nominal.values())] for s in [ref, *specs]]

    def scenario_at(pt: tuple[float, ...]) -> Scenario:
        kw = _base_kwargs()
        if base_rz:
            kw["randomization"] = dict(base_rz)
        for f, x in zip(factors, pt, strict=True):
            FACTORS[f.name][0](kw, x)
        return Scenario(name="robustness", split="robustness", env_kwargs=kw, episodes=episodes,
                        seed_base=EVAL_SEED_BASE)

    raw: dict[tuple[tuple[float, ...], str], Any] = {}
    if backend is not None:
        unique = {(pt, spec.name): spec for pt, spec in jobs}
        raw = backend.run_scenarios([(k, scenario_at(k[0]), spec) for k, spec in unique.items()], episodes,
                                    progress=progress, desc="robustness")
        jobs = []
    it: Any = jobs
    if progress and jobs:
        from tqdm import tqdm

        it = tqdm(jobs, desc="robustness", unit="run", leave=False)
    for pt, spec in it:
        if (pt, spec.name) in raw:
            continue
        raw[(pt, spec.name)] = run_scenario(scenario_at(pt), spec, episodes)
    ref_nominal = raw[(tuple(nominal.values()), ref.name)].score_error_m.mean()
    rows = []
    for pt in points:
        for spec in specs:
            run = raw[(pt, spec.name)]
            err = aggregate(run.score_error_m)
            # score = reference error / mean error; its CI maps the CI of the mean error
            score = {"mean": float(ref_nominal / max(err.mean, 1e-12)),
                     "ci_low": float(ref_nominal / max(err.ci_high, 1e-12)),
                     "ci_high": float(ref_nominal / max(err.ci_low, 1e-12)), "n": err.n}
            succ = np.array([m.success for m in run.metrics], dtype=float)
            rows.append({
                **{f.name: x for f, x in zip(factors, pt, strict=True)},
                "policy": spec.name,
                "score": score,
                "success": aggregate(succ).to_dict(),
                "rms_error_m": aggregate(run.score_error_m).to_dict(),
                "diverged_fraction": float(np.mean([m.diverged for m in run.metrics])),
                "lost_fraction": float(np.mean([m.lost_track for m in run.metrics])),
            })
    return {
        "factors": [{"name": f.name, "values": list(f.values), "description": FACTORS[f.name][2]} for f in factors],
        "policies": [s.name for s in specs],
        "episodes": episodes,
        "seeds": list(range(EVAL_SEED_BASE, EVAL_SEED_BASE + episodes)),
        "score_definition": "mean RMS error of the tuned NFTSM at nominal conditions / the policy's mean RMS error",
        "randomization": base_rz,
        # how the learned agents' networks were evaluated (auv_gym.benchmark.policies.INFERENCE)
        "agent_inference": "portable",
        "rows": rows,
    }


def write(study: dict[str, Any], out: Path, plots: bool = True) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "robustness.json", out / "robustness.csv", out / "robustness.md"]
    files[0].write_text(json.dumps(study, indent=1) + "\n")
    names = [f["name"] for f in study["factors"]]
    with files[1].open("w") as f:
        f.write(",".join([*names, "policy", "score_mean", "score_ci_low", "score_ci_high", "success_mean",
                          "rms_error_m_mean", "rms_error_m_ci_low", "rms_error_m_ci_high", "lost_fraction"]) + "\n")
        for r in study["rows"]:
            f.write(",".join([*(f"{r[n]:.6g}" for n in names), r["policy"], *(f"{r['score'][k]:.6g}" for k in
                             ("mean", "ci_low", "ci_high")), f"{r['success']['mean']:.6g}",
                              *(f"{r['rms_error_m'][k]:.6g}" for k in ("mean", "ci_low", "ci_high")),
                              f"{r['lost_fraction']:.6g}"]) + "\n")
    lines = [f"| {' | '.join(names)} | policy | score [95% CI] | success | RMS error [m] |",
             "|" + "---|" * (len(names) + 4)]
    for r in study["rows"]:
        s = r["score"]
        lines.append(f"| {' | '.join(f'{r[n]:.3g}' for n in names)} | {r['policy']} | {s['mean']:.3f} "
                     f"[{s['ci_low']:.3f}, {s['ci_high']:.3f}] | {r['success']['mean']:.0%} | "
                     f"{r['rms_error_m']['mean']:.3g} |")
    files[2].write_text("\n".join(lines) + "\n")
    if plots:
        files += _plots(study, out)
    return files


def _plots(study: dict[str, Any], out: Path) -> list[Path]:
    from auv_gym.plotting import _plt

    plt = _plt()
    names = [f["name"] for f in study["factors"]]
    files = []
    if len(names) == 1:
        fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
        for j, pol in enumerate(study["policies"]):
            rows = [r for r in study["rows"] if r["policy"] == pol]
            x = [r[names[0]] for r in rows]
            for ax, key, label in zip(axes, ("score", "success", "rms_error_m"),
                                      ("score (1 = tuned NFTSM at nominal)", "success rate", "RMS error [m]"),
                                      strict=True):
                m = np.array([r[key]["mean"] for r in rows])
                lo = np.array([r[key]["ci_low"] for r in rows])
                hi = np.array([r[key]["ci_high"] for r in rows])
                ax.plot(x, m, "o-", color=f"C{j}", label=pol, ms=3)
                ax.fill_between(x, lo, hi, color=f"C{j}", alpha=0.2)
                ax.set_xlabel(names[0])
                ax.set_ylabel(label)
        axes[2].set_yscale("log")
        axes[0].legend(fontsize=8)
        for ax in axes:
            ax.grid(True, alpha=0.3)
        fig.suptitle(f"Robustness to {names[0]} ({study['episodes']} episodes per point, 95% CI)")
        fig.tight_layout()
        files.append(out / f"robustness_{names[0]}.png")
        fig.savefig(files[-1], dpi=100)
        plt.close(fig)
    else:
        xs, ys = (study["factors"][0]["values"], study["factors"][1]["values"])
        pols = study["policies"]
        fig, axes = plt.subplots(1, len(pols), figsize=(4.5 * len(pols), 3.8), squeeze=False)
        for ax, pol in zip(axes[0], pols, strict=True):
            grid = np.full((len(ys), len(xs)), np.nan)
            for r in study["rows"]:
                if r["policy"] == pol:
                    grid[ys.index(r[names[1]]), xs.index(r[names[0]])] = r["score"]["mean"]
            hx = (xs[-1] - xs[0]) / max(len(xs) - 1, 1) / 2
            hy = (ys[-1] - ys[0]) / max(len(ys) - 1, 1) / 2
            im = ax.imshow(grid, origin="lower", aspect="auto", vmin=0, vmax=1.2, cmap="viridis",
                           extent=(xs[0] - hx, xs[-1] + hx, ys[0] - hy, ys[-1] + hy))
            ax.set_title(pol, fontsize=9)
            ax.set_xlabel(names[0])
            ax.set_ylabel(names[1])
            fig.colorbar(im, ax=ax, label="score")
        fig.suptitle("Mean score over the grid (1 = tuned NFTSM at nominal)")
        fig.tight_layout()
        files.append(out / f"robustness_{names[0]}_{names[1]}.png")
        fig.savefig(files[-1], dpi=100)
        plt.close(fig)
    return files


DESCRIPTION = """\
Sweep one or two factors over a grid and score policies at every grid point.

Each point is an evaluation scenario (random training-family references on the
evaluation seeds, random starts, 30 s) with the factor applied to the simulated
plant; the controllers keep the nominal model. Writes robustness.json, .csv and
.md, and plots of score, success rate and RMS error against the factor with 95%
confidence intervals (a heat-map for two factors).

A factor is NAME=LO:HI:N (N evenly spaced values) or NAME=V1,V2,...:
  disturbance       scale of the paper's constant disturbance (d_u 0.7, d_r 0.45)
  damping_scale     the damping coefficients Xu, Yv, Nr / nominal
  mass_scale        the mass, inertia and added masses / nominal
  added_mass_scale  the added masses Xu_dot, Yv_dot, Nr_dot / nominal
  current_speed     an ocean current of that speed [m/s], random direction
  noise_scale       measurement noise / the dr preset's
  delay_steps       an input delay in control periods (whole numbers)
  lag_tau_s         a first-order actuator lag time constant [s]

--randomization sets a base domain randomisation at every point; a factor
replaces the part it varies.

Policies are given as for 'auv-gym bench'.

""" + TRUST

EPILOG = """\
examples:
  auv-gym robustness --factor disturbance=0:2:3 --episodes 2
  auv-gym robustness --factor damping_scale=0.5:1.5:5 --policy nftsm --policy ntsmc
  auv-gym robustness --factor mass_scale=0.8,1.2 --factor current_speed=0,0.3 --no-plots
  auv-gym robustness --factor noise_scale=0:2:3 --randomization dr --out out/rob_dr"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--factor", action="append", required=True, metavar="NAME=GRID",
                   help="a factor and its grid, LO:HI:N or V1,V2,... (one or two factors, each once)")
    p.add_argument("--policy", action="append", default=None, metavar="SPEC",
                   help="policy to score, as for bench (repeatable; default: nftsm and ntsmc)")
    p.add_argument("--episodes", type=int_in(1), default=8, metavar="N",
                   help="episodes per grid point (default: 8)")
    p.add_argument("--out", default="out/robustness", metavar="DIR", help="output folder (default: out/robustness)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--randomization", default=None, metavar="SPEC",
                   help="base domain randomisation at every grid point: a preset (dr, none) or a .json/.toml file")
    from auv_gym.distributed import add_backend_arguments

    add_backend_arguments(p)


def run(args: argparse.Namespace) -> int:
    from auv_gym.randomization import resolve

    # every argument is checked before the sweep, which can take minutes
    try:
        factors = [parse_factor(f) for f in args.factor]
        for f in factors:
            for x in f.values:
                FACTORS[f.name][0](_base_kwargs(), x)
        if args.randomization is not None:
            resolve(args.randomization)
    except ValueError as e:
        raise UsageError(str(e)) from e
    names = [f.name for f in factors]
    if len(names) > 2:
        raise UsageError(f"--factor given {len(names)} times: give one or two factors")
    if len(set(names)) != len(names):
        raise UsageError(f"--factor {names[0]} given twice: give each factor once, with all its values")
    out = check_out_dir(args.out)
    policies = args.policy or ["nftsm", "ntsmc"]
    load_policies("auv-gym robustness", policies)
    t0 = time.perf_counter()
    with backend_context(args) as backend:
        study = sweep(policies, factors, episodes=args.episodes, progress=not args.no_progress,
                      randomization=args.randomization, backend=backend)
    files = write(study, out, plots=not args.no_plots)
    print((out / "robustness.md").read_text())
    print(f"{len(study['rows'])} rows in {time.perf_counter() - t0:.1f} s; wrote {', '.join(map(str, files))}")
    return 0
