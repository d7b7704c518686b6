"""The package stands alone: nothing under auv_gym/ reads a path relative to the repository, the
shipped agents and configs are package data found through importlib.resources, and the version
lives in one place (the Cargo workspace). The wheel itself is checked by tests/wheel_job.sh."""

from __future__ import annotations

import ast
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import pytest

import auv_gym
from auv_gym import agents
from auv_gym.benchmark import load_policy, run_benchmark
from auv_gym.train import ALGOS, default_config_path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = Path(auv_gym.__file__).resolve().parent


def repo_relative_reads(source: str, filename: str = "<string>") -> list[str]:
    """What in ``source`` reaches outside the package by a path: ``__file__``, ``.parents[...]``,
    a string naming ``baselines`` (the repository's folder) or going up with ``..``. Docstrings
    are prose and not looked at."""
    tree = ast.parse(source, filename)
    docstrings = {id(node.body[0].value) for node in ast.walk(tree)
                  if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
                  and node.body and isinstance(node.body[0], ast.Expr)
                  and isinstance(node.body[0].value, ast.Constant)}
    found = []
    for node in ast.walk(tree):
        where = f"{filename}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Name) and node.id == "__file__":
            found.append(f"{where}: __file__")
        elif isinstance(node, ast.Attribute) and node.attr == "parents":
            found.append(f"{where}: .parents")
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings
              and ("baselines/" in node.value or node.value == "baselines" or "../" in node.value
                   or node.value == "..")):
            found.append(f"{where}: {node.value!r}")
    return found


def test_the_scan_finds_each_kind_of_repository_path() -> None:
    bad = ('"""Docstrings may mention baselines/README.md."""\n'
           "from pathlib import Path\n"
           "A = Path(__file__).resolve().parents[2] / 'baselines' / 'agents'\n"
           "B = 'baselines/configs/ppo.toml'\n"
           "C = Path('x') / '..' / 'y'\n"
           "D = '../data/x.json'\n")
    found = repo_relative_reads(bad)
    assert sorted(f.split(": ", 1)[1] for f in found) == sorted(
        ["__file__", ".parents", "'baselines'", "'baselines/configs/ppo.toml'", "'..'", "'../data/x.json'"])
    assert repo_relative_reads('"""About baselines/ and ../ only in prose."""\nX = "auv_gym/configs"\n') == []


def test_nothing_under_the_package_reads_a_path_relative_to_the_repository() -> None:
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) > 20
    found = [f for p in files for f in repo_relative_reads(p.read_text(encoding="utf-8"), str(p.relative_to(PACKAGE)))]
    assert found == []


def test_every_shipped_agent_is_package_data_and_on_the_scoreboard() -> None:
    names = agents.names()
    # the committed scoreboard lists every shipped agent under its name, and nothing else learned
    board = json.loads((REPO / "baselines/results/bench/results.json").read_text())
    learned = [p for p in board["policies"] if p.startswith(("ppo", "sac"))]
    assert names == sorted(learned) and len(names) == 25
    for name in names:
        folder = agents.path(name)
        assert folder.resolve().is_relative_to(PACKAGE / "agents")
        assert sorted(f.name for f in folder.iterdir() if f.is_file()) == sorted(agents.REQUIRED_FILES)


def _strings(x: Any) -> list[str]:
    if isinstance(x, str):
        return [x]
    if isinstance(x, dict):
        return [s for v in x.values() for s in _strings(v)]
    if isinstance(x, list):
        return [s for v in x for s in _strings(v)]
    return []


@pytest.mark.parametrize("name", agents.names())
def test_a_shipped_agent_loads_scores_and_has_a_portable_run_record(name: str) -> None:
    record = agents.info(name)
    assert record["algo"] in ALGOS and record["env"].startswith("auv_gym/") and record["timesteps"] > 0
    absolute = [s for s in _strings(record) if s.startswith("/") or "/work/" in s or "/home/" in s]
    assert absolute == []
    # a packaged config is the one the agent was trained with: the file its record names when
    # the package still has it at that version (ppo_wide.toml), else by version: 2 is the default
    # (ppo.toml, sac.toml), version 1 is kept as ppo_v1.toml / sac_v1.toml
    version = record["config"]["version"]
    default = default_config_path(record["algo"])
    packaged = default if version == 2 else default.with_name(f"{record['algo']}_v{version}.toml")
    named = default.with_name(Path(record["config_file"]).name)
    if named.exists() and tomllib.loads(named.read_text())["version"] == version:
        packaged = named
    with packaged.open("rb") as f:
        assert record["config"] == tomllib.load(f)
    evals = agents.evaluations(name)
    assert evals and evals[-1]["timesteps"] <= record["timesteps"]
    spec = load_policy(name)
    assert spec.name == name and spec.kind == "sb3"
    res = run_benchmark([agents.load(name)], scenarios=["paper_line"], progress=False)
    assert math.isfinite(res.scores[name]["suite_score"])


def test_unknown_agent_names_list_the_known_ones() -> None:
    for call in (agents.path, agents.info, agents.load, agents.evaluations):
        with pytest.raises(ValueError, match=r"unknown agent 'ppo_seed9': expected one of .*ppo_v1_seed0"):
            call("ppo_seed9")
    with pytest.raises(ValueError, match=r"shipped agent \(.*sac_v1_seed0.*\)"):
        load_policy("ppo_seed9")


def test_an_incomplete_shipped_agent_is_an_error_not_a_skip(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    from auv_gym.cli import main

    good = agents.path("ppo_seed0")
    broken = tmp_path / "ppo_broken"
    broken.mkdir()
    for f in ("model.zip", "run.json", "evaluations.csv"):  # no vecnormalize.pkl
        (broken / f).write_bytes((good / f).read_bytes())
    monkeypatch.setattr(agents, "_root", lambda: tmp_path)
    assert agents.names() == ["ppo_broken"]
    with pytest.raises(ValueError, match=r"ppo_broken.*lacks vecnormalize\.pkl"):
        agents.load("ppo_broken")
    assert main(["bench", "--scenarios", "paper_line", "--no-plots", "--no-progress",
                 "--out", str(tmp_path / "b")]) == 2
    assert "lacks vecnormalize.pkl" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def test_bench_scores_the_shipped_agents_by_default_and_by_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    import auv_gym.benchmark as bench
    from auv_gym.cli import main

    seen: list[list[Any]] = []
    real = bench.run_benchmark

    def spy(policies: list[Any], **kw: Any) -> Any:
        # records what bench asked for, then scores only the first policy of it (for time)
        seen.append([getattr(p, "name", p) for p in policies])  # bench resolves names to PolicySpecs first
        return real(policies[:1], **kw)

    monkeypatch.setattr(bench, "run_benchmark", spy)
    args = ["--scenarios", "paper_line", "--no-plots", "--no-progress"]
    assert main(["bench", "--policy", "ppo_v1_seed0", *args, "--out", str(tmp_path / "one")]) == 0
    # the benchmark adds its reference, the tuned NFTSM
    assert json.loads((tmp_path / "one" / "results.json").read_text())["policies"] == ["NFTSM", "ppo_v1_seed0"]
    assert main(["bench", *args, "--out", str(tmp_path / "all")]) == 0
    assert seen == [["ppo_v1_seed0"],
                    ["NFTSM", "NTSMC", "NFTSM (paper gains)", "NTSMC (paper gains)", "zero", "random",
                     *agents.names()]]
    capsys.readouterr()


def test_the_training_configs_are_package_data() -> None:
    for algo in ALGOS:
        p = default_config_path(algo)
        assert p.resolve().is_relative_to(PACKAGE / "configs") and p.name == f"{algo}.toml"
        with p.open("rb") as f:
            assert tomllib.load(f)["algo"] == algo
    with pytest.raises(ValueError, match="invalid algo = 'dqn': expected one of ppo, sac"):
        default_config_path("dqn")


def test_the_version_lives_in_the_cargo_workspace() -> None:
    workspace = tomllib.loads((REPO / "Cargo.toml").read_text())["workspace"]["package"]["version"]
    assert auv_gym.__version__ == workspace
    py = tomllib.loads((REPO / "rust/py/Cargo.toml").read_text())["package"]
    assert py["version"] == {"workspace": True}
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert "version" not in project and project["dynamic"] == ["version"]


def test_without_stable_baselines3_bench_says_what_to_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    import importlib.util

    from auv_gym.cli import main

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "stable_baselines3" else real(name, *a))
    assert main(["bench", "--no-plots", "--no-progress", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'auv-gym[sb3]'" in err and "--policy nftsm" in err
    with pytest.raises(ImportError, match=r"needs stable-baselines3: pip install 'auv-gym\[sb3\]'"):
        load_policy("ppo_v1_seed0")
    assert main(["robustness", "--factor", "mass_scale=1.0", "--policy", "ppo_seed1", "--no-plots", "--no-progress",
                 "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'auv-gym[sb3]'" in err
    # the controllers need no extra
    assert main(["bench", "--policy", "nftsm", "--scenarios", "paper_line", "--no-plots", "--no-progress",
                 "--out", str(tmp_path / "c")]) == 0
