"""The ``auv-gym`` command line as a user meets it: help texts written for the terminal, and
every failure reported as one line on stderr with exit status 2 (bad argument), 1 (failure
while running) or 130 (Ctrl-C), with the traceback only under ``--debug``."""

from __future__ import annotations

import os
import pickle
import shlex
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import pytest

import auv_gym
from auv_gym.cli import COMMANDS, build_parser, main

ROOT = Path(auv_gym.__file__).resolve().parents[1]


def _one_error_line(err: str, command: str) -> str:
    """The single line of ``err``, checked to be an ``auv-gym <command>: error:`` line."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    prog = f"auv-gym {command}" if command else "auv-gym"
    assert lines[0].startswith(f"{prog}: error: "), err
    assert "Traceback" not in err
    return lines[0]


# --- help texts -----------------------------------------------------------------------------

@pytest.mark.parametrize("command", [None, *COMMANDS])
def test_help_is_plain_text_with_examples(command: str | None, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--help"] if command is None else [command, "--help"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    for markup in ("``", ":mod:", ":data:", ":func:", ":class:", "SPEC §"):
        assert markup not in out, f"{markup!r} in the help of {command}"
    assert "add_arguments" not in out and "Each command lives" not in out
    assert "\nexamples:\n  auv-gym " in out
    examples = [ln.strip() for ln in out.split("examples:", 1)[1].splitlines() if ln.startswith("  auv-gym ")]
    assert examples
    parser = build_parser()
    for ex in examples:
        parser.parse_args(shlex.split(ex)[1:])  # a usage error would exit: every example is valid


def test_bullet_lists_keep_their_lines(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--help"]) == 0
    out = capsys.readouterr().out
    assert "\n  nftsm, ntsmc " in out and "\n  zero, random " in out
    assert main(["robustness", "--help"]) == 0
    out = capsys.readouterr().out
    assert "\n  disturbance " in out and "\n  lag_tau_s " in out


@pytest.mark.parametrize("command", ["bench", "robustness", "train"])
def test_help_says_pickled_files_must_be_trusted(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([command, "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "pickled" in out and "trust" in out


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"auv-gym {auv_gym.__version__}"


# --- usage errors: one line, exit 2, before any work -----------------------------------------

def _forbid(monkeypatch: pytest.MonkeyPatch, target: str) -> None:
    def ran(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError(f"{target} ran despite a bad argument")

    monkeypatch.setattr(target, ran)


@pytest.fixture
def a_file(tmp_path: Path) -> Path:
    f = tmp_path / "a_file"
    f.write_text("x")
    return f


@pytest.mark.parametrize(("argv", "forbidden"), [
    (["bench", "--no-progress"], "auv_gym.benchmark.run_benchmark"),
    (["robustness", "--factor", "disturbance=0:1:2", "--no-progress"], "auv_gym.robustness.sweep"),
    (["reproduce"], "auv_gym.reproduce.run_cases"),
    (["demo"], "gymnasium.make"),
    (["train", "--algo", "ppo", "--timesteps", "10"], "auv_gym.train.train"),
])
@pytest.mark.parametrize("below", [False, True])
def test_unwritable_out_fails_before_the_run(argv: list[str], forbidden: str, below: bool, a_file: Path,
                                             monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    _forbid(monkeypatch, forbidden)
    out = a_file / "sub" if below else a_file
    assert main([*argv, "--out", str(out)]) == 2
    line = _one_error_line(capsys.readouterr().err, argv[0])
    assert f"--out {out}" in line and "not a folder" in line


@pytest.mark.parametrize("option", ["--json", "--markdown"])
def test_perf_checks_its_output_files_first(option: str, a_file: Path, tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    _forbid(monkeypatch, "auv_gym.perf.bench.main")
    assert main(["perf", "--quick", option, str(a_file / "x.json")]) == 2
    assert option in _one_error_line(capsys.readouterr().err, "perf")
    assert main(["perf", "--quick", option, str(tmp_path)]) == 2  # a folder
    assert "is a folder" in _one_error_line(capsys.readouterr().err, "perf")


def test_out_in_a_folder_that_cannot_be_written(monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    # /sys refuses new files even to root (who ignores mode bits, so a chmod'ed folder would not do)
    _forbid(monkeypatch, "auv_gym.reproduce.run_cases")
    assert main(["reproduce", "--out", "/sys/auv-gym-test/paper"]) == 2
    assert "cannot write" in _one_error_line(capsys.readouterr().err, "reproduce")


@pytest.mark.parametrize(("argv", "fragment"), [
    (["bench", "--scenarios", ","], "--scenarios ','"),
    (["bench", "--scenarios", " , ,"], "no names given"),
    (["bench", "--episodes", "0"], "must be >= 1"),
    (["bench", "--policy", "nope"], "unknown policy"),
    (["bench", "--policy", "missing/model.zip"], "does not exist"),
    (["bench", "--suite", "v9"], "unknown suite"),
    (["train", "--algo", "ppo", "--timesteps", "inf"], "whole number of steps in [1, 1e+12]"),
    (["train", "--algo", "ppo", "--timesteps", "nan"], "whole number of steps"),
    (["train", "--algo", "ppo", "--timesteps", "0"], "whole number of steps in [1,"),
    (["train", "--algo", "ppo", "--timesteps", "-5"], "whole number of steps in [1,"),
    (["train", "--algo", "ppo", "--timesteps", "2.5"], "whole number"),
    (["train", "--algo", "ppo", "--timesteps", "100", "--checkpoint-every", "0"], "--checkpoint-every: 0"),
    (["train", "--algo", "ppo", "--timesteps", "100", "--checkpoint-every", "-1"], "must be >= 1"),
    (["train", "--algo", "ppo", "--timesteps", "100", "--config", "no/such.toml"], "--config no/such.toml"),
    (["reproduce", "--dt", "1e-9"], "must be in [2e-05, 0.01]"),
    (["reproduce", "--dt", "0.5"], "must be in [2e-05, 0.01]"),
    (["reproduce", "--dt", "nan"], "must be in"),
    (["perf", "--sizes", "0"], "--sizes: 0 is out of range: must be in [1, 1048576]"),
    (["perf", "--sizes", "64", "-3"], "must be in [1,"),
    (["perf", "--repeats", "0"], "--repeats"),
    (["perf", "--min-time", "inf"], "--min-time"),
    (["demo", "--env", "bogus"], "--env 'bogus': the demo runs the auv_gym ids: auv_gym/Tracking-v0"),
    (["demo", "--env", "CartPole-v1"], "--env 'CartPole-v1'"),
    (["demo", "--seed", "-1"], "--seed"),
    (["robustness", "--factor", "disturbance=0:1:2", "--factor", "disturbance=1,2"], "disturbance given twice"),
    (["robustness", "--factor", "mass_scale=1", "--factor", "mass_scale=1.1"], "given twice"),
    (["robustness", "--factor", "mass_scale=1", "--factor", "disturbance=1", "--factor", "damping_scale=1"],
     "give one or two factors"),
    (["robustness", "--factor", "bogus=0:1:2"], "unknown factor"),
    (["robustness", "--factor", "delay_steps=0.5"], "whole number"),
    (["robustness", "--factor", "disturbance=0:1:2", "--randomization", "nope"], "nope"),
    (["robustness", "--factor", "disturbance=0:1:2", "--episodes", "0"], "--episodes"),
    (["robustness", "--factor", "disturbance=0:1:2", "--policy", "nope"], "unknown policy"),
    (["nonsense"], "invalid choice"),
])
def test_usage_errors(argv: list[str], fragment: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                      capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)  # nothing may be written: the default --out is relative
    for target in ("auv_gym.benchmark.run_benchmark", "auv_gym.robustness.sweep", "auv_gym.reproduce.run_cases",
                   "auv_gym.train.train", "auv_gym.perf.bench.main", "gymnasium.make"):
        _forbid(monkeypatch, target)
    assert main(argv) == 2
    line = _one_error_line(capsys.readouterr().err, argv[0] if argv[0] in COMMANDS else "")
    assert fragment in line, line
    assert list(tmp_path.iterdir()) == []


# --- runtime errors: one line, exit 1 -------------------------------------------------------

@pytest.fixture(scope="module")
def agent(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An untrained PPO model saved as <tmp>/agent/model.zip with its vecnormalize.pkl."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([lambda: auv_gym.TrackingEnv(horizon_s=2.0)]))
    folder = tmp_path_factory.mktemp("agent")
    PPO("MlpPolicy", venv, n_steps=64, batch_size=32, seed=0, device="cpu").save(str(folder / "model.zip"))
    venv.save(str(folder / "vecnormalize.pkl"))
    return folder / "model.zip"


def _rewrite(src: Path, dst: Path, change: dict[str, bytes | None]) -> Path:
    """A copy of the zip ``src`` with members replaced (bytes) or dropped (None)."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for name in zin.namelist():
            data = change.get(name, zin.read(name))
            if data is not None:
                zout.writestr(name, data)
    return dst


def _bench(policy: str, out: Path) -> list[str]:
    return ["bench", "--policy", policy, "--scenarios", "paper_line", "--episodes", "1", "--no-plots",
            "--no-progress", "--out", str(out)]


def _error_after_note(err: str, command: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    notes = [ln for ln in lines if ": note: " in ln]
    return _one_error_line("\n".join(ln for ln in lines if ln not in notes), command)


def test_corrupt_policy_pth(agent: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = _rewrite(agent, tmp_path / "bad" / "model.zip", {"policy.pth": b"garbage"})
    assert main(_bench(str(bad), tmp_path / "o")) == 1
    line = _error_after_note(capsys.readouterr().err, "bench")
    assert str(bad) in line and "cannot load the PPO model" in line
    assert not (tmp_path / "o").exists()  # failed before any scenario ran


def test_zip_without_spaces(agent: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    with zipfile.ZipFile(agent) as z:
        data = json.loads(z.read("data"))
    del data["observation_space"], data["action_space"]
    bad = _rewrite(agent, tmp_path / "nospaces.zip", {"data": json.dumps(data).encode()})
    assert main(_bench(str(bad), tmp_path / "o")) == 1
    line = _error_after_note(capsys.readouterr().err, "bench")
    assert str(bad) in line and "KeyError" in line and "observation_space" in line


def test_vecnormalize_of_the_wrong_type(agent: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "wrong"
    folder.mkdir()
    (folder / "model.zip").write_bytes(agent.read_bytes())
    (folder / "vecnormalize.pkl").write_bytes(pickle.dumps({"obs_rms": [1, 2]}))
    assert main(_bench(str(folder / "model.zip"), tmp_path / "o")) == 1
    line = _error_after_note(capsys.readouterr().err, "bench")
    assert str(folder / "vecnormalize.pkl") in line and "builtins.dict" in line and "VecNormalize" in line
    (folder / "vecnormalize.pkl").write_bytes(b"not a pickle")
    assert main(_bench(str(folder / "model.zip"), tmp_path / "o")) == 1
    line = _error_after_note(capsys.readouterr().err, "bench")
    assert str(folder / "vecnormalize.pkl") in line and "cannot read" in line


@pytest.fixture
def policies_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    (tmp_path / "cli_test_policies.py").write_text(
        "def broken(obs):\n    raise ZeroDivisionError('the policy divided by zero')\n\n"
        "def interrupt(obs):\n    raise KeyboardInterrupt\n\n"
        "def wrong_shape(obs):\n    return [0.0, 0.0, 0.0]\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    return "cli_test_policies"


def test_a_callable_policy_that_raises(policies_module: str, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    spec = f"{policies_module}:broken"
    assert main(_bench(spec, tmp_path / "o")) == 1
    line = _one_error_line(capsys.readouterr().err, "bench")
    assert f"policy '{spec}' raised ZeroDivisionError: the policy divided by zero" in line
    assert main(_bench(f"{policies_module}:wrong_shape", tmp_path / "o")) == 1
    assert "expected (" in _one_error_line(capsys.readouterr().err, "bench")
    # robustness reports it the same way
    assert main(["robustness", "--factor", "disturbance=0,1", "--episodes", "1", "--policy", spec,
                 "--no-progress", "--no-plots", "--out", str(tmp_path / "r")]) == 1
    assert "ZeroDivisionError" in _one_error_line(capsys.readouterr().err, "robustness")


def test_debug_shows_the_traceback(policies_module: str, tmp_path: Path) -> None:
    spec = f"{policies_module}:broken"
    with pytest.raises(RuntimeError, match="divided by zero") as info:
        main(["--debug", *_bench(spec, tmp_path / "o")])
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    with pytest.raises(RuntimeError):  # after the command too
        main([*_bench(spec, tmp_path / "o"), "--debug"])


def test_ctrl_c_is_one_line_and_130(policies_module: str, tmp_path: Path,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    assert main(_bench(f"{policies_module}:interrupt", tmp_path / "o")) == 130
    err = capsys.readouterr().err
    assert err.strip() == "auv-gym bench: interrupted"


def test_an_unexpected_exception_names_its_type(monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    import auv_gym.demo

    def boom(args: Any) -> int:
        raise KeyError("observation_space")

    monkeypatch.setattr(auv_gym.demo, "run", boom)
    assert main(["demo"]) == 1
    assert _one_error_line(capsys.readouterr().err, "demo") == "auv-gym demo: error: KeyError: observation_space"

    def assertion(args: Any) -> int:
        raise AssertionError

    monkeypatch.setattr(auv_gym.demo, "run", assertion)
    assert main(["demo"]) == 1
    assert _one_error_line(capsys.readouterr().err, "demo") == "auv-gym demo: error: AssertionError"


def test_a_rust_panic_is_one_line_too(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """pyo3's PanicException derives from BaseException, not Exception."""
    import auv_gym.demo

    class PanicException(BaseException):
        pass

    def panic(args: Any) -> int:
        raise PanicException("index out of bounds\nnote: run with RUST_BACKTRACE=1")

    monkeypatch.setattr(auv_gym.demo, "run", panic)
    assert main(["demo"]) == 1
    assert (_one_error_line(capsys.readouterr().err, "demo")
            == "auv-gym demo: error: PanicException: index out of bounds")


def test_library_errors_name_the_file(agent: Path, tmp_path: Path) -> None:
    from auv_gym.benchmark import load_policy

    bad = _rewrite(agent, tmp_path / "bad.zip", {"policy.pth": b"garbage"})
    with pytest.raises(ValueError, match=r"bad\.zip: cannot load the PPO model \(UnpicklingError"):
        load_policy(str(bad))  # when it is resolved, before any scenario


# --- trust ----------------------------------------------------------------------------------

def test_a_policy_file_from_elsewhere_prints_a_note(agent: Path, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    assert main(_bench(str(agent), tmp_path / "o")) == 0
    err = capsys.readouterr().err
    notes = [ln for ln in err.splitlines() if ": note: " in ln]
    assert notes == [f"auv-gym bench: note: loading pickled files from {agent.parent} "
                     "(model.zip, vecnormalize.pkl); only load files you trust"]
    assert main(_bench("nftsm", tmp_path / "o")) == 0
    assert ": note: " not in capsys.readouterr().err


def test_package_files_print_no_note(agent: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    from auv_gym.cli import note_pickled

    pkg = tmp_path / "site" / "auv_gym"
    shipped = pkg / "agents" / "x" / "model.zip"
    shipped.parent.mkdir(parents=True)
    shipped.write_bytes(agent.read_bytes())
    monkeypatch.setattr(auv_gym, "__file__", str(pkg / "__init__.py"))
    note_pickled("auv-gym bench", [str(shipped)])
    assert capsys.readouterr().err == ""
    note_pickled("auv-gym bench", [str(agent)])
    assert "only load files you trust" in capsys.readouterr().err


# --- end to end, as a process ---------------------------------------------------------------

def _cli(*argv: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "auv_gym.cli", *argv], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300, check=False)


def test_process_exit_codes(agent: Path, tmp_path: Path) -> None:
    p = _cli("--version", cwd=tmp_path)
    assert (p.returncode, p.stdout.strip()) == (0, f"auv-gym {auv_gym.__version__}")
    p = _cli("bench", "--scenarios", ",", cwd=tmp_path)
    assert p.returncode == 2
    _one_error_line(p.stderr, "bench")
    bad = _rewrite(agent, tmp_path / "bad" / "model.zip", {"policy.pth": b"garbage"})
    p = _cli(*_bench(str(bad), tmp_path / "o"), cwd=tmp_path)
    assert p.returncode == 1
    assert str(bad) in _error_after_note(p.stderr, "bench")
    p = _cli("train", "--algo", "ppo", "--timesteps", "0", cwd=tmp_path)
    assert p.returncode == 2
    _one_error_line(p.stderr, "train")


def test_policy_specs_resolve_before_the_run(capsys: pytest.CaptureFixture[str]) -> None:
    """bench and robustness resolve every --policy first; PolicySpec objects (as a registry of
    shipped agents may give) pass through, without a note."""
    from auv_gym.benchmark import load_policy
    from auv_gym.cli import UsageError, load_policies

    zero = load_policy("zero")
    got = load_policies("auv-gym bench", [zero, "nftsm"])
    assert got[0] is zero and got[1].name == "NFTSM"
    assert capsys.readouterr().err == ""
    with pytest.raises(UsageError, match="cannot import policy"):
        load_policies("auv-gym bench", ["no_such_module_xyz:f"])
