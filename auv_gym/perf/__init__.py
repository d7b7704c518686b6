"""``auv-gym perf``: throughput of the kernel and the bindings, side by side in one run.

Measures, as medians of several repeats on the same machine in the same run (the repeats are
interleaved across measurements, so that a busy spell of a shared machine hits all of them
alike): the single env
(bare and through ``gymnasium.make``, with a no-op env through ``gymnasium.make`` as the
wrapper floor), the native vector env at several batch sizes on 1 and 2 threads, the
independent pure-Python and NumPy implementations of the same env
(:mod:`auv_gym.perf.numpy_env`), ``SyncVectorEnv`` over the single env, the kernel's call
overhead and the batched NFTSM evaluation; and the paths people train on
(:func:`auv_gym.perf.bench.realistic_paths`): PaperCircle-v1 (fixed reference),
RandomTracking-v1, RandomTracking-v1 with each field of the ``"dr"`` randomisation preset alone,
and RandomTrackingDR-v1, at N = 1024 and 4096 on 1 and 2 threads, in ns per env-step (median
and min–max over the repeats) and as ratios to PaperCircle-v1 and of 2 threads over 1, plus
the cost of a reset of a random-reference and of a DR env. Prints Markdown tables (the
README's) and the target ratios, and writes both plus the raw numbers as JSON with
``--json``/``--markdown``. Default run: about three minutes.
"""

from __future__ import annotations

import argparse

__all__ = ["add_arguments", "run"]


SIZE_MAX = 1 << 20

DESCRIPTION = """\
Throughput of the kernel and the bindings, side by side in one run.

Measures the single env (bare and through gymnasium.make, with a no-op env
through gymnasium.make as the wrapper floor), the native vector env at several
batch sizes on 1 and 2 threads, independent pure-Python and NumPy
implementations of the same env, SyncVectorEnv over the single env, the
kernel's call overhead and the batched NFTSM evaluation. Then the paths people
train on, in ns per env-step at N = 1024 and 4096 on 1 and 2 threads:
PaperCircle-v1 (fixed reference), RandomTracking-v1 and -v2, RandomTracking-v1
with each field of the "dr" randomisation preset alone, and RandomTrackingDR-v1,
-v2, -v4 and -v5, each as a ratio to PaperCircle-v1 and with its 2-thread
speed-up; and the cost of one reset of a RandomTracking-v1/-v2 and of a
RandomTrackingDR-v1/-v2/-v4/-v5 env (--realistic-only: that table alone).

Every figure is the median of several repeats on the same machine in the same
run; the repeats are interleaved across measurements, so that a busy spell of a
shared machine hits all of them alike. On glibc the run keeps 64 MiB at the top
of the heap (M_TOP_PAD), so that the NumPy baseline does not fault its
temporaries in again at every step. Prints a Markdown table and the target
ratios; --json and --markdown also write them to files. The default run takes
about three minutes; --sizes does not change the realistic-paths table."""

EPILOG = """\
examples:
  auv-gym perf --quick
  auv-gym perf --sizes 1 64 1024 --repeats 3
  auv-gym perf --realistic-only --repeats 5
  auv-gym perf --json out/perf.json --markdown out/perf.md"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from auv_gym.cli import float_in, int_in

    parser.add_argument("--sizes", type=int_in(1, SIZE_MAX), nargs="+", default=[1, 64, 1024, 4096, 16384],
                        metavar="N", help=f"batch sizes of the vector envs, in [1, {SIZE_MAX}] "
                                          "(default: 1 64 1024 4096 16384)")
    parser.add_argument("--repeats", type=int_in(1, 1000), default=7, metavar="N",
                        help="interleaved repeats of every measurement; the median is reported (default: 7)")
    parser.add_argument("--min-time", type=float_in(0.0, 60.0, lo_open=True), default=0.2, metavar="SECONDS",
                        help="seconds per repeat, in (0, 60]; the number of steps is calibrated to it "
                             "(default: 0.2)")
    parser.add_argument("--sync-max", type=int_in(0, SIZE_MAX), default=1024, metavar="N",
                        help="largest N for SyncVectorEnv, which is slow (default: 1024)")
    parser.add_argument("--json", default=None, metavar="FILE", help="write the raw results to this JSON file")
    parser.add_argument("--markdown", default=None, metavar="FILE", help="write the Markdown tables to this file")
    parser.add_argument("--quick", action="store_true", help="tiny sizes and one short repeat (smoke test)")
    parser.add_argument("--realistic-only", action="store_true",
                        help="measure only the realistic-paths table (the paths people train on and the reset "
                             "cost); --sizes and --sync-max do not apply")


def run(args: argparse.Namespace) -> int:
    from auv_gym.cli import check_out_file
    from auv_gym.perf.bench import main

    # the output files are checked before the measurements, which take minutes
    for option, path in (("--json", args.json), ("--markdown", args.markdown)):
        if path is not None:
            check_out_file(path, option)
    return main(args)
