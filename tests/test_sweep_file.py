"""Sweep files: the shipped ones parse into the documented trials, bad values are named by
their dotted path, and without Ray the command says what to install."""

from __future__ import annotations

import sys

import pytest

from auv_gym.cli import main
from auv_gym.distributed.sweep import example_path, load_sweep, trial_config


def test_the_example_is_ppo_3_seeds_by_2_learning_rates() -> None:
    sw = load_sweep(example_path("ppo_lr"))
    assert sw["algo"] == "ppo" and sw["seeds"] == [0, 1, 2]
    assert sw["grid"] == {"learning_rate": [3e-4, 1e-3]}
    cfg = trial_config(sw, {"learning_rate": 1e-3}, "none")
    assert cfg["hyperparameters"]["learning_rate"] == 1e-3
    assert cfg["hyperparameters"]["n_steps"] == 256 and cfg["vec"]["n_envs"] == 8
    assert cfg["env"] == "auv_gym/RandomTracking-v1"
    assert cfg["env_kwargs"]["randomization"] is not None
    assert load_sweep(example_path("tiny"))["timesteps"] == 256


@pytest.mark.parametrize(("text", "field"), [
    ('algo = "dqn"\ntimesteps = 10', "sweep.algo"),
    ('algo = "ppo"\ntimesteps = 0', "sweep.timesteps"),
    ('algo = "ppo"\ntimesteps = 10\nseeds = [-1]', "sweep.seeds"),
    ('algo = "ppo"\ntimesteps = 10\n[grid]\nlearning_rate = 3e-4', "sweep.grid.learning_rate"),
    ('algo = "ppo"\ntimesteps = 10\n[distributions]\nlr = { loguniform = [0, 1] }',
     "sweep.distributions.lr.loguniform"),
    ('algo = "ppo"\ntimesteps = 10\n[distributions]\nlr = { normal = [0, 1] }', "sweep.distributions.lr"),
    ('algo = "ppo"\ntimesteps = 10\nlearning_rate = 1', "sweep.learning_rate"),
    ('algo = "ppo"\ntimesteps = 10\n[eval]\nevery_steps = 0', "sweep.eval.every_steps"),
    ('algo = "ppo"\ntimesteps = 10\n[asha]\nreduction_factor = 1', "sweep.asha.reduction_factor"),
])
def test_bad_sweep_values_are_named(tmp_path, text, field) -> None:
    f = tmp_path / "s.toml"
    f.write_text(text + "\n")
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        load_sweep(f)


def test_sweep_without_ray_says_what_to_install(monkeypatch, capsys, tmp_path) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)
    assert main(["sweep", str(example_path("tiny")), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "pip install" in err
