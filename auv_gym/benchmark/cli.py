"""``auv-gym bench``: score policies on the standard suite and write the scoreboard, tables and
plots (the text of ``auv-gym bench --help`` is :data:`DESCRIPTION` and :data:`EPILOG`)."""

from __future__ import annotations

import argparse
import importlib.util
import time

from auv_gym.benchmark.suite import DEFAULT_SUITE, SUITES
from auv_gym.cli import TRUST, UsageError, backend_context, check_out_dir, int_in, load_policies

DEFAULT_POLICIES = ["nftsm", "ntsmc", "nftsm-paper", "ntsmc-paper", "zero", "random"]

DESCRIPTION = """\
Score policies on a benchmark suite and write the scoreboard, tables and plots.

With no --policy it scores the built-in baselines (tuned NFTSM and NTSMC, their
paper-gain variants, the zero and random references) and the trained agents
shipped with the package. The tuned NFTSM is always run: it is the score's
reference (score 1).

A policy is one of:
  nftsm, ntsmc             the model-based baselines with the tuned gains
  nftsm-paper, ntsmc-paper the same with the paper's gains
  zero, random             reference policies
  NAME                     a trained agent shipped with the package
                           (ppo_v1_seed0, sac_v1_seed0, ...: auv_gym.agents.names())
  PATH.zip                 a stable-baselines3 model (PPO, SAC, TD3, A2C); a
                           vecnormalize.pkl beside it normalises the observations
  MODULE:ATTRIBUTE         a Python callable f(obs_batch) -> action_batch, or an
                           object with SB3's predict()

""" + TRUST

EPILOG = """\
examples:
  auv-gym bench
  auv-gym bench --episodes 2 --no-plots --out out/bench_quick
  auv-gym bench --policy nftsm --policy zero --scenarios paper_line,circle_calm
  auv-gym bench --policy runs/ppo_seed0/model.zip --out out/bench_ppo

Writes results.json, scoreboard.csv, scoreboard.md and (unless --no-plots) PNG
plots to --out, and prints the scoreboard."""


def shipped_agents() -> list[str]:
    """The names of the reference agents shipped in the package (:func:`auv_gym.agents.names`)."""
    from auv_gym import agents

    return agents.names()


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", action="append", default=None, metavar="SPEC",
                   help="policy to score (repeatable; see above; default: the baselines and the shipped agents)")
    p.add_argument("--suite", default=DEFAULT_SUITE,
                   help=f"suite name: one of {', '.join(sorted(SUITES))} (default: {DEFAULT_SUITE})")
    p.add_argument("--scenarios", default=None, metavar="NAMES",
                   help="comma-separated scenario names (default: all of the suite's)")
    p.add_argument("--episodes", type=int_in(1), default=None, metavar="N",
                   help="episodes per scenario (default: the suite's)")
    p.add_argument("--out", default="out/bench", metavar="DIR", help="output folder (default: out/bench)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    from auv_gym.distributed import add_backend_arguments

    add_backend_arguments(p)


def parse_names(text: str | None, option: str) -> list[str] | None:
    """A comma-separated list of names (None: not given); an empty list is a usage error."""
    if text is None:
        return None
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise UsageError(f"{option} {text!r}: no names given; expected comma-separated names")
    return names


def run(args: argparse.Namespace) -> int:
    from auv_gym.benchmark import get_suite, run_benchmark
    from auv_gym.benchmark.report import scoreboard_markdown

    # everything that can be checked is checked before the run, which can take minutes
    if not args.policy and importlib.util.find_spec("stable_baselines3") is None:
        raise UsageError("scoring the shipped agents needs stable-baselines3: pip install 'auv-gym[sb3]' "
                         "(or score only the controllers: --policy nftsm --policy ntsmc)")
    policies = args.policy if args.policy else DEFAULT_POLICIES + shipped_agents()
    scenarios = parse_names(args.scenarios, "--scenarios")
    out = check_out_dir(args.out)
    try:
        get_suite(args.suite, scenarios)
    except ValueError as e:
        raise UsageError(str(e)) from e
    specs = load_policies("auv-gym bench", policies)
    t0 = time.perf_counter()
    with backend_context(args) as backend:
        res = run_benchmark(specs, suite=args.suite, scenarios=scenarios, episodes=args.episodes,
                            progress=not args.no_progress, backend=backend)
    files = res.write(out, plots=not args.no_plots)
    print(scoreboard_markdown(res))
    print(f"{len(res.policies)} policies x {len(res.scenarios)} scenarios in {time.perf_counter() - t0:.1f} s; "
          f"wrote {', '.join(str(f) for f in files)}")
    return 0
