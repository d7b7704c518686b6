"""The ``auv-gym`` command line.

Each command lives in its own module exposing ``DESCRIPTION`` and ``EPILOG`` (plain text for
the terminal), ``add_arguments(parser)`` and ``run(args) -> int``; heavy imports happen only
when it runs. :func:`main` turns every failure into one line on stderr: exit 2 for a bad
argument (argparse's errors and :class:`UsageError`), 1 for a failure while running, 130 for
Ctrl-C; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import math
import os
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

__all__ = ["COMMANDS", "UsageError", "backend_context", "check_out_dir", "check_out_file", "load_policies", "main",
           "note_pickled"]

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

DESCRIPTION = """\
auv-gym: a reinforcement-learning benchmark for trajectory tracking of an
underactuated AUV (Gymnasium environments, model-based baselines, scoring).

Run 'auv-gym COMMAND --help' for the options of a command."""

EPILOG = """\
examples:
  auv-gym demo
  auv-gym bench --episodes 2
  auv-gym reproduce --out out/paper
  auv-gym train --algo ppo --timesteps 2048 --out runs/ppo_smoke

Errors are one line on stderr, with exit status 2 for a bad argument, 1 for a
failure while running and 130 for Ctrl-C; --debug shows the traceback."""

#: the trust paragraph of the commands whose ``--policy`` takes stable-baselines3 files
TRUST = """\
Trust: SB3 .zip files and the vecnormalize.pkl beside them are pickled, and
loading one runs the code it contains: only load files you trust. The shipped
agents are loaded from the package's own files; for any other .zip a one-line
note on stderr names the files that are loaded."""


class UsageError(ValueError):
    """A bad command-line value, found by a command before it runs: exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (``auv-gym bench: error: ...``), as for errors
    found while running; the usage itself is in ``--help``."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _formatter(prog: str) -> argparse.HelpFormatter:
    # descriptions and epilogs are written for the terminal: keep their line breaks
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=32)


def _fmt(x: float) -> str:
    return f"{x:g}"


def int_in(lo: int, hi: int | None = None) -> Callable[[str], int]:
    """An argparse ``type``: an integer in ``[lo, hi]`` (``hi`` None: no upper bound)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid integer {text!r}") from None
        if v < lo or (hi is not None and v > hi):
            rng = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
            raise argparse.ArgumentTypeError(f"{v} is out of range: must be {rng}")
        return v

    parse.__name__ = "integer"
    return parse


def float_in(lo: float, hi: float, lo_open: bool = False) -> Callable[[str], float]:
    """An argparse ``type``: a finite number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid number {text!r}") from None
        if not (math.isfinite(v) and (lo < v if lo_open else lo <= v) and v <= hi):
            rng = f"{'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}]"
            raise argparse.ArgumentTypeError(f"{text} is out of range: must be in {rng}")
        return v

    parse.__name__ = "number"
    return parse


def _first_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe(folder: Path) -> None:
    """Writes and removes a temporary file in an existing ``folder`` (root ignores the mode
    bits, so ``os.access`` would not tell)."""
    fd, name = tempfile.mkstemp(prefix=".auv-gym-probe-", dir=folder)
    os.close(fd)
    os.unlink(name)


def check_out_dir(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """Checks, before any work, that the output folder ``path`` exists or can be created and
    can be written, without creating it.

    Raises:
        UsageError: naming the option, the path and why.
    """
    p = Path(path)
    base = _first_existing(p)
    try:
        if not base.is_dir():
            what = "is a file" if base == p.absolute() else f"is below a file ({base})"
            raise UsageError(f"{option} {p}: {what}, not a folder")
        _probe(base)
    except OSError as e:
        raise UsageError(f"{option} {p}: cannot write to {base} ({e.strerror or e})") from e
    return p


def check_out_file(path: str | os.PathLike[str], option: str) -> Path:
    """Checks that the output file ``path`` can be written (its folder exists or can be
    created, and it is not a folder), without creating anything.

    Raises:
        UsageError: naming the option, the path and why.
    """
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{option} {p}: is a folder, not a file")
    base = _first_existing(p.parent)
    try:
        if not base.is_dir():
            raise UsageError(f"{option} {p}: {base} is a file, not a folder")
        _probe(base)
    except OSError as e:
        raise UsageError(f"{option} {p}: cannot write to {base} ({e.strerror or e})") from e
    return p


def note_pickled(prog: str, specs: Sequence[Any]) -> None:
    """Prints the one-line trust notice for every SB3 ``.zip`` policy in ``specs`` that is not
    one of the package's own files (specs that are not strings are skipped)."""
    import auv_gym

    pkg = Path(auv_gym.__file__).resolve().parent
    for s in specs:
        if not isinstance(s, str) or not s.strip().lower().endswith(".zip"):
            continue
        s = s.strip()
        path = Path(s).resolve()
        if path.is_relative_to(pkg) or not path.is_file():
            continue
        files = [path.name] + (["vecnormalize.pkl"] if path.with_name("vecnormalize.pkl").is_file() else [])
        print(f"{prog}: note: loading pickled files from {path.parent} ({', '.join(files)}); "
              "only load files you trust", file=sys.stderr)


def load_policies(prog: str, specs: Sequence[Any]) -> list[Any]:
    """Resolves ``--policy`` specs before a run (PolicySpec objects pass through), after the
    trust notice of :func:`note_pickled`.

    Raises:
        UsageError: a name, path or ``module:attribute`` that does not resolve, or a policy whose
            optional dependency is not installed.
        ValueError: a model file that exists but does not load (a runtime error).
    """
    from auv_gym.benchmark.policies import PolicySpec, load_policy

    note_pickled(prog, specs)
    out: list[Any] = []
    for p in specs:
        if isinstance(p, PolicySpec):
            out.append(p)
            continue
        try:
            out.append(load_policy(p))
        except ImportError as e:  # a missing extra: the message says what to install
            raise UsageError(str(e)) from e
        except ValueError as e:
            if p.strip().lower().endswith(".zip") and Path(p.strip()).is_file():
                raise
            raise UsageError(str(e)) from e
    return out


@contextlib.contextmanager
def backend_context(args: argparse.Namespace) -> Iterator[Any]:
    """The backend that ``--backend``/``--ray-address`` ask for, for the duration of a run:
    ``None`` for the local backend, else a started Ray backend, shut down on exit if it started
    Ray itself.

    Raises:
        UsageError: the options do not go together, or Ray is not installed (the message says
            what to install).
    """
    from auv_gym.distributed import backend_from_args

    try:
        backend = backend_from_args(args)
    except ValueError as e:
        raise UsageError(str(e)) from e
    with backend if backend is not None else contextlib.nullcontext():
        yield backend


def _message(e: BaseException) -> str:
    """One line for an exception: its message's first line, with the type where the message
    alone does not say what went wrong."""
    text = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    first = lines[0] if lines else ""
    if isinstance(e, (ValueError, TypeError, OSError, RuntimeError, MemoryError, ImportError)) and first:
        return first
    name = type(e).__name__
    return f"{name}: {first}" if first else name


def build_parser() -> argparse.ArgumentParser:
    """The parser of every available command."""
    from auv_gym import __version__

    common = _Parser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the full traceback of an error")
    parser = _Parser(prog="auv-gym", description=DESCRIPTION, epilog=EPILOG, formatter_class=_formatter,
                     parents=[common])
    parser.add_argument("--version", action="version", version=f"auv-gym {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", title="commands")
    for name, (module, help_text) in COMMANDS.items():
        try:
            if importlib.util.find_spec(module) is None:
                continue
        except ModuleNotFoundError:
            continue
        mod = importlib.import_module(module)
        p = sub.add_parser(name, help=help_text, description=getattr(mod, "DESCRIPTION", help_text),
                           epilog=getattr(mod, "EPILOG", None), formatter_class=_formatter, parents=[common])
        mod.add_arguments(p)
        p.set_defaults(func=mod.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs ``auv-gym`` with ``argv`` (default: the process's) and returns its exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version and argparse's usage errors
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    prog = f"auv-gym {args.command}"
    debug = bool(getattr(args, "debug", False))
    func: Callable[[argparse.Namespace], Any] = args.func
    try:
        return int(func(args))
    except SystemExit:
        raise
    except KeyboardInterrupt:
        if debug:
            raise
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except UsageError as e:
        if debug:
            raise
        print(f"{prog}: error: {_message(e)}", file=sys.stderr)
        return 2
    except BaseException as e:  # also a Rust panic (pyo3_runtime.PanicException)
        if debug or isinstance(e, GeneratorExit):
            raise
        print(f"{prog}: error: {_message(e)}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    # run the imported module's main, not this __main__ copy: the commands raise
    # auv_gym.cli.UsageError, which is another class than __main__.UsageError
    from auv_gym.cli import main as _main

    sys.exit(_main())
