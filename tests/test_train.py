"""The training pipeline: smoke runs of PPO and SAC on the native vector env, resume,
seeded reproducibility, and scoring of the shipped agents."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import pytest

import auv_gym.train as train_mod
from auv_gym import agents
from auv_gym.benchmark import run_benchmark
from auv_gym.train import train


def _params(path: Path) -> list:
    import stable_baselines3
    import torch

    algo = json.loads((path.parent / "run.json").read_text())["algo"].upper()
    model = getattr(stable_baselines3, algo).load(str(path), device="cpu")
    return [p.detach().clone() for p in model.policy.parameters()] if isinstance(model.policy, torch.nn.Module) else []


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_smoke_train_and_score(algo: str, tmp_path: Path) -> None:
    out = tmp_path / algo
    rec = train(algo, None, 3000, seed=0, out=out, progress=False, tensorboard=False, eval_enabled=False,
                checkpoint_every=1000)
    assert rec["timesteps"] >= 3000 and (out / "model.zip").is_file() and (out / "vecnormalize.pkl").is_file()
    # no --config: the package's config, recorded by its place in the package
    assert rec["config_file"] == f"auv_gym/configs/{algo}.toml"
    assert (out / "checkpoints").is_dir() and any((out / "checkpoints").glob("step_*/vecnormalize.pkl"))
    res = run_benchmark([str(out / "model.zip")], scenarios=["paper_line", "circle_calm"], episodes=2,
                        progress=False)
    assert math.isfinite(res.scores[algo]["suite_score"])


@pytest.mark.slow
def test_training_is_seeded_and_reproducible(tmp_path: Path) -> None:
    import torch

    a = train("ppo", None, 2048, seed=3, out=tmp_path / "a", progress=False, tensorboard=False, eval_enabled=False)
    b = train("ppo", None, 2048, seed=3, out=tmp_path / "b", progress=False, tensorboard=False, eval_enabled=False)
    assert a["timesteps"] == b["timesteps"]
    pa, pb = _params(tmp_path / "a" / "model.zip"), _params(tmp_path / "b" / "model.zip")
    assert pa and all(torch.equal(x, y) for x, y in zip(pa, pb, strict=True))


@pytest.mark.slow
def test_resume_continues_from_the_newest_checkpoint(tmp_path: Path) -> None:
    out = tmp_path / "r"
    train("ppo", None, 4096, seed=1, out=out, progress=False, tensorboard=False, eval_enabled=False,
          checkpoint_every=2048)
    rec = train("ppo", None, 8192, seed=1, out=out, resume=True, progress=False, tensorboard=False,
                eval_enabled=False, checkpoint_every=2048)
    assert rec["resumed_from"] is not None and rec["timesteps"] >= 8192


def test_shipped_agents_load_and_score() -> None:
    # every agent of the registry, on one scenario (tests/test_package.py checks each one alone)
    names = agents.names()
    assert names, "no shipped agents in auv_gym/agents"
    res = run_benchmark([agents.load(n) for n in names], scenarios=["paper_line"], progress=False)
    for n in names:
        assert math.isfinite(res.scores[n]["suite_score"])
        run = agents.info(n)
        assert run["timesteps"] > 0 and run["hardware"]["cpu"]


def test_bad_config(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('version = 1\nalgo = "dqn"\nenv = "x"\n[vec]\n[hyperparameters]\n')
    with pytest.raises(ValueError, match="algo"):
        train("ppo", None, 10, seed=0, out=tmp_path / "o", config=bad, progress=False)


def test_checkpoints_once_per_period_after_a_resume(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """`--checkpoint-every N` saves one checkpoint per N steps; resumed at 5000 with N = 1000,
    the old counter (N, 2N, ... behind the step count) saved at five vector steps in a row."""
    pytest.importorskip("stable_baselines3")

    saved: list[str] = []
    monkeypatch.setattr(train_mod, "save_run", lambda model, folder: saved.append(folder.name))
    cb = train_mod._Callbacks.make(10_000, tmp_path, {"algo": "ppo"}, 1000, False, 0)
    cb.model = SimpleNamespace(num_timesteps=5000)  # type: ignore[assignment]
    for _ in range(15):
        cb.model.num_timesteps += 100
        cb._on_step()
    assert saved == ["step_000005100", "step_000006000"]


def test_train_rejects_bad_counts_as_a_library(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    with pytest.raises(ValueError, match="checkpoint_every = 0"):
        train("ppo", None, 100, seed=0, out=tmp_path, checkpoint_every=0, progress=False)
    with pytest.raises(ValueError, match="timesteps = 0"):
        train("ppo", None, 0, seed=0, out=tmp_path, progress=False)
