"""The ``auv-gym`` command line. Each command lives in its own module exposing
``add_arguments(parser)`` and ``run(args) -> int``; heavy imports happen only when it runs."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from collections.abc import Sequence

#: command -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "bench": ("auv_gym.benchmark.cli", "score policies on the standard suite (scoreboard, tables, plots)"),
    "reproduce": ("auv_gym.reproduce", "reproduce the paper's cases, Tables 1-2 and figures"),
    "train": ("auv_gym.train", "train PPO or SAC with stable-baselines3"),
    "robustness": ("auv_gym.robustness", "sweep disturbance / parameter factors and score policies"),
    "perf": ("auv_gym.perf", "throughput benchmark of the kernel and the bindings"),
    "demo": ("auv_gym.demo", "short demo rollout that writes a trajectory plot"),
    "sweep": ("auv_gym.distributed.sweep", "training sweeps on Ray Tune: seeds x hyperparameters, resumable"),
}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="auv-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, help_text) in COMMANDS.items():
        try:
            if importlib.util.find_spec(module) is None:
                continue
        except ModuleNotFoundError:
            continue
        mod = importlib.import_module(module)
        p = sub.add_parser(name, help=help_text, description=mod.__doc__)
        mod.add_arguments(p)
        p.set_defaults(func=mod.run)
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
