"""``auv-gym perf``: throughput of the kernel and the bindings, side by side in one run.

Measures, as medians of several repeats on the same machine in the same run (the repeats are
interleaved across measurements, so that a busy spell of a shared machine hits all of them
alike): the single env
(bare and through ``gymnasium.make``, with a no-op env through ``gymnasium.make`` as the
wrapper floor), the native vector env at several batch sizes on 1 and 2 threads, the
independent pure-Python and NumPy implementations of the same env
(:mod:`auv_gym.perf.numpy_env`), ``SyncVectorEnv`` over the single env, the kernel's call
overhead and the batched NFTSM evaluation. Prints a Markdown table (the README's) and the
target ratios, and writes both plus the raw numbers as JSON with ``--json``/``--markdown``.
Default run: about a minute and a half.
"""

from __future__ import annotations

import argparse

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096, 16384],
                        help="batch sizes of the vector envs (default: 1 64 1024 4096 16384)")
    parser.add_argument("--repeats", type=int, default=7,
                        help="interleaved repeats of every measurement; the median is reported")
    parser.add_argument("--min-time", type=float, default=0.2,
                        help="seconds per repeat (the number of steps is calibrated to it)")
    parser.add_argument("--sync-max", type=int, default=1024, help="largest N for SyncVectorEnv (slow)")
    parser.add_argument("--json", default=None, help="write the raw results to this JSON file")
    parser.add_argument("--markdown", default=None, help="write the Markdown tables to this file")
    parser.add_argument("--quick", action="store_true", help="tiny sizes and one short repeat (smoke test)")


def run(args: argparse.Namespace) -> int:
    from auv_gym.perf.bench import main

    return main(args)
