"""``auv-gym bench``: score policies on the standard suite and write the scoreboard, tables and
plots. With no arguments it scores the built-in baselines (tuned NFTSM and NTSMC, their
paper-gain variants, zero and random references) and the shipped trained agents."""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time

DEFAULT_POLICIES = ["nftsm", "ntsmc", "nftsm-paper", "ntsmc-paper", "zero", "random"]


def shipped_agents() -> list[str]:
    """The names of the reference agents shipped in the package (:func:`auv_gym.agents.names`)."""
    from auv_gym import agents

    return agents.names()


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", action="append", default=None,
                   help="policy to score (repeatable): nftsm, ntsmc, nftsm-paper, ntsmc-paper, zero, random, "
                        "a shipped agent (ppo_v1_seed0, ...), a path to an SB3 .zip, or module:attribute "
                        "(default: baselines and shipped agents)")
    p.add_argument("--suite", default="v0", help="suite name (default v0)")
    p.add_argument("--scenarios", default=None, help="comma-separated scenario names (default: all)")
    p.add_argument("--episodes", type=int, default=None, help="episodes per scenario (default: the suite's)")
    p.add_argument("--out", default="out/bench", help="output folder (default out/bench)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from auv_gym.benchmark import run_benchmark
    from auv_gym.benchmark.report import scoreboard_markdown

    if not args.policy and importlib.util.find_spec("stable_baselines3") is None:
        print("auv-gym bench: error: scoring the shipped agents needs stable-baselines3: "
              "pip install 'auv-gym[sb3]' (or score only the controllers: --policy nftsm --policy ntsmc)",
              file=sys.stderr)
        return 2
    policies = args.policy if args.policy else DEFAULT_POLICIES + shipped_agents()
    scenarios = [s.strip() for s in args.scenarios.split(",") if s.strip()] if args.scenarios else None
    t0 = time.perf_counter()
    try:
        res = run_benchmark(policies, suite=args.suite, scenarios=scenarios, episodes=args.episodes,
                            progress=not args.no_progress)
    except (ValueError, FileNotFoundError, ImportError) as e:
        print(f"auv-gym bench: error: {e}", file=sys.stderr)
        return 2
    files = res.write(args.out, plots=not args.no_plots)
    print(scoreboard_markdown(res))
    print(f"{len(res.policies)} policies x {len(res.scenarios)} scenarios in {time.perf_counter() - t0:.1f} s; "
          f"wrote {', '.join(str(f) for f in files)}")
    return 0
