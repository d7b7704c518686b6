"""Soak test: many env-steps through the native vector env, watching memory, NaNs and exceptions.

    python baselines/soak.py --steps 5e7 --out docs/soak.md

Random actions (uniform in [-1.5, 1.5], so clipping is exercised) drive each configuration of
:data:`CONFIGS` in turn (several env ids, randomisation presets, both autoreset modes); the env
is closed and rebuilt every ``--rebuild-every`` env-steps, and reset with a fresh seed. Every
``--bad-every`` vector steps, a batch of actions with a NaN, an inf or a wrong shape is passed
and must be rejected with ``ValueError``, leaving the next step unaffected. What is counted:

- the process's resident memory (``VmRSS`` from ``/proc/self/status``) over time;
- non-finite observations, rewards and infos (must be 0);
- exceptions: the expected rejections of bad actions, and any other (must be 0);
- episodes (terminated, truncated).

Writes a Markdown report (``--out``); the exit status is 1 if a NaN or an unexpected exception
was seen, or if memory grew by more than ``--max-rss-growth-mb`` after the warm-up.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import auv_gym
from auv_gym.randomization import PRESETS as RZ_PRESETS
from auv_gym.train import cpu_name

#: (label, env id, extra kwargs of gym.make_vec)
CONFIGS: list[tuple[str, str, dict[str, Any]]] = [
    ("RandomTracking-v1", "auv_gym/RandomTracking-v1", {}),
    ("RandomTrackingDR-v1 (dr)", "auv_gym/RandomTrackingDR-v1", {}),
    ("RandomTrackingDR-v1, context in the observation, same_step",
     "auv_gym/RandomTrackingDR-v1",
     {"randomization": {**RZ_PRESETS["dr"], "context": "observation"}, "autoreset_mode": "same_step"}),
    ("Tracking-v0 + dr, lemniscate, context in info", "auv_gym/Tracking-v0",
     {"trajectory": "lemniscate", "randomization": {**RZ_PRESETS["dr"], "context": "info"}}),
    ("PaperLineDisturbed-v0, same_step", "auv_gym/PaperLineDisturbed-v0", {"autoreset_mode": "same_step"}),
    ("RandomTracking-v0, lawnmower, short horizon", "auv_gym/RandomTracking-v0",
     {"trajectory": "lawnmower", "horizon_s": 2.0}),
]


def rss_mb() -> float:
    """Resident set size of this process [MiB] (``VmRSS``; NaN where /proc is missing)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


@dataclass
class Tally:
    steps: int = 0
    vector_steps: int = 0
    episodes_terminated: int = 0
    episodes_truncated: int = 0
    nan_obs: int = 0
    nan_reward: int = 0
    nan_info: int = 0
    rejected_bad_actions: int = 0
    unrejected_bad_actions: int = 0
    unexpected: list[str] = field(default_factory=list)
    seconds: float = 0.0


def _finite_infos(infos: dict[str, Any]) -> int:
    bad = 0
    for k, v in infos.items():
        if k.startswith("_") or not isinstance(v, np.ndarray) or v.dtype.kind != "f":
            continue
        bad += int(np.count_nonzero(~np.isfinite(v)))
    return bad


@dataclass
class Sampler:
    """RSS samples every ``every`` env-steps of the whole run."""

    every: int
    t0: float = field(default_factory=time.perf_counter)
    steps: int = 0
    next_at: int = 0
    rows: list[tuple[float, int, float]] = field(default_factory=list)

    def add(self, n: int) -> None:
        self.steps += n
        if self.steps >= self.next_at:
            self.rows.append((time.perf_counter() - self.t0, self.steps, rss_mb()))
            self.next_at += self.every


def soak_one(env_id: str, kwargs: dict[str, Any], steps: int, num_envs: int, rebuild_every: int, bad_every: int,
             seed: int, tally: Tally, sampler: Sampler) -> None:
    rng = np.random.default_rng(seed)
    done = 0
    while done < steps:
        env = None
        try:
            env = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", num_threads=1,
                               **kwargs)
            env.reset(seed=int(rng.integers(2**31)))
            chunk = min(rebuild_every, steps - done)
            k = 0
            while k * num_envs < chunk:
                if bad_every and tally.vector_steps % bad_every == bad_every - 1:
                    bad = rng.uniform(-1, 1, (num_envs, 2)).astype(np.float32)
                    kind = tally.vector_steps // bad_every % 3
                    if kind == 0:
                        bad[rng.integers(num_envs), rng.integers(2)] = np.nan
                    elif kind == 1:
                        bad[rng.integers(num_envs), rng.integers(2)] = np.inf
                    else:
                        bad = bad[:-1] if num_envs > 1 else bad.reshape(-1)[:1]
                    try:
                        env.step(bad)
                        tally.unrejected_bad_actions += 1
                    except ValueError:
                        tally.rejected_bad_actions += 1
                a = rng.uniform(-1.5, 1.5, (num_envs, 2)).astype(np.float32)
                obs, rew, term, trunc, infos = env.step(a)
                tally.nan_obs += int(np.count_nonzero(~np.isfinite(obs)))
                tally.nan_reward += int(np.count_nonzero(~np.isfinite(rew)))
                tally.nan_info += _finite_infos(infos)
                tally.episodes_terminated += int(np.count_nonzero(term))
                tally.episodes_truncated += int(np.count_nonzero(trunc))
                tally.steps += num_envs
                tally.vector_steps += 1
                k += 1
                sampler.add(num_envs)
            done += k * num_envs
        except Exception:  # counted and reported, the soak goes on
            tally.unexpected.append(f"{env_id} {kwargs}: {traceback.format_exc(limit=3)}")
            if len(tally.unexpected) > 100:
                return
            done += num_envs
        finally:
            if env is not None:
                env.close()


def report(args: argparse.Namespace, per_config: list[tuple[str, Tally]], total: Tally,
           samples: list[tuple[float, int, float]], growth: float, ok: bool) -> str:
    lines = [
        "# Soak test",
        "",
        f"`python baselines/soak.py --steps {int(args.steps)} --num-envs {args.num_envs} --seed {args.seed}` "
        f"(auv_gym {auv_gym.__version__}, Python {platform.python_version()}, NumPy {np.__version__}, "
        f"{cpu_name()}, {os.cpu_count()} cores shared with other jobs, one kernel thread: wall times are "
        "indicative only). Random actions in [-1.5, 1.5] through the native "
        f"vector env, rebuilt every {args.rebuild_every:,} env-steps; every {args.bad_every:,} vector steps "
        "a batch with a NaN, an inf or a wrong shape, which must raise `ValueError`. "
        "Regenerate with the command above; the script exits 1 on a NaN, an unexpected exception or "
        f"memory growth above {args.max_rss_growth_mb:g} MiB after the warm-up.",
        "",
        f"**Result: {'pass' if ok else 'FAIL'}.** {total.steps:,} env-steps in {total.seconds:,.0f} s "
        f"({total.steps / max(total.seconds, 1e-9) / 1e6:.2f} M steps/s); non-finite observations "
        f"{total.nan_obs}, rewards {total.nan_reward}, infos {total.nan_info}; unexpected exceptions "
        f"{len(total.unexpected)}; bad actions rejected {total.rejected_bad_actions:,} of "
        f"{total.rejected_bad_actions + total.unrejected_bad_actions:,}; RSS growth after the warm-up "
        f"{growth:+.1f} MiB.",
        "",
        "## Per configuration",
        "",
        "| configuration | env-steps | episodes ended (terminated / truncated) | non-finite obs / reward / info | "
        "bad actions rejected | unexpected exceptions |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for label, t in per_config:
        lines.append(f"| {label} | {t.steps:,} | {t.episodes_terminated:,} / {t.episodes_truncated:,} | "
                     f"{t.nan_obs} / {t.nan_reward} / {t.nan_info} | {t.rejected_bad_actions:,} / "
                     f"{t.rejected_bad_actions + t.unrejected_bad_actions:,} | {len(t.unexpected)} |")
    lines += ["", "## Resident memory over time", "", "| time [s] | env-steps | RSS [MiB] |", "|---:|---:|---:|"]
    for t, n, r in samples:
        lines.append(f"| {t:,.0f} | {n:,} | {r:.1f} |")
    if total.unexpected:
        lines += ["", "## Unexpected exceptions (first 5)", ""]
        for u in total.unexpected[:5]:
            lines += ["```", u.rstrip(), "```"]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=float, default=5e7, help="total env-steps (default 5e7)")
    p.add_argument("--num-envs", type=int, default=256)
    p.add_argument("--rebuild-every", type=int, default=2_000_000, help="env-steps between rebuilding the env")
    p.add_argument("--bad-every", type=int, default=997, help="vector steps between bad actions (0: none)")
    p.add_argument("--samples", type=int, default=20, help="RSS samples over the run")
    p.add_argument("--max-rss-growth-mb", type=float, default=64.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=None, help="Markdown report (default: print only)")
    args = p.parse_args(argv)
    if not (args.steps >= 1 and args.num_envs >= 1 and args.rebuild_every >= args.num_envs and args.samples >= 2):
        p.error("need --steps >= 1, --num-envs >= 1, --rebuild-every >= --num-envs, --samples >= 2")
    if args.out is not None and not args.out.parent.is_dir():
        p.error(f"--out: no folder {args.out.parent}")
    # the -v0 ids are soaked on purpose
    warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
    total_steps = int(args.steps)
    per = total_steps // len(CONFIGS)
    sampler = Sampler(every=max(total_steps // args.samples, 1))
    sampler.add(0)
    total = Tally()
    per_config: list[tuple[str, Tally]] = []
    for i, (label, env_id, kwargs) in enumerate(CONFIGS):
        t = Tally()
        start = time.perf_counter()
        soak_one(env_id, kwargs, per, args.num_envs, args.rebuild_every, args.bad_every, args.seed + i, t, sampler)
        t.seconds = time.perf_counter() - start
        per_config.append((label, t))
        for name in ("steps", "vector_steps", "episodes_terminated", "episodes_truncated", "nan_obs", "nan_reward",
                     "nan_info", "rejected_bad_actions", "unrejected_bad_actions", "seconds"):
            setattr(total, name, getattr(total, name) + getattr(t, name))
        total.unexpected += t.unexpected
        print(f"{label}: {t.steps:,} steps in {t.seconds:.0f} s, RSS {rss_mb():.1f} MiB", file=sys.stderr)
    samples = sampler.rows
    if samples[-1][1] != sampler.steps:
        samples.append((time.perf_counter() - sampler.t0, sampler.steps, rss_mb()))
    # growth after the warm-up: from the first sample after the first configuration ran
    warm = next((r for (_, n, r) in samples if n >= per), samples[0][2])
    growth = max(r for (_, _, r) in samples) - warm
    ok = (total.nan_obs == total.nan_reward == total.nan_info == 0 and not total.unexpected
          and total.unrejected_bad_actions == 0 and growth <= args.max_rss_growth_mb)
    text = report(args, per_config, total, samples, growth, ok)
    if args.out is not None:
        args.out.write_text(text)
    print(text)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
