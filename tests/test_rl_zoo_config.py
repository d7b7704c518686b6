"""The RL Baselines3 Zoo hyperparameter file ships inside the package and says what
``auv-gym train --algo ppo`` does."""

from __future__ import annotations

import ast
from importlib.resources import files
from typing import Any

import gymnasium as gym
import pytest

import auv_gym
from auv_gym.train import default_config_path, load_config

yaml = pytest.importorskip("yaml")  # rl_zoo3 reads the file with PyYAML

ZOO_FILE = files("auv_gym") / "configs" / "rl_zoo3" / "ppo.yml"


def _zoo() -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load(ZOO_FILE.read_text(encoding="utf-8"))
    return data


def test_the_zoo_file_is_package_data_for_registered_v1_v3_v4_and_v5_ids() -> None:
    hyper = _zoo()
    assert {"auv_gym/RandomTracking-v1", "auv_gym/RandomTracking-v3", "auv_gym/RandomTrackingDR-v4",
            "auv_gym/RandomTrackingDR-v5"} <= set(hyper)
    for env_id in hyper:
        assert env_id in auv_gym.ENV_IDS and env_id in gym.registry
        assert env_id.endswith(("-v1", "-v3", "-v4", "-v5"))
    # every id of the two newest task versions (each has only the DR id)
    newest = [i for i in auv_gym.ENV_IDS if i.endswith(("-v4", "-v5"))]
    assert len(newest) == 2 and set(newest) <= set(hyper)


def test_the_zoo_hyperparameters_are_the_train_config() -> None:
    cfg = load_config(default_config_path("ppo"))
    hp = dict(cfg["hyperparameters"])
    net_arch, log_std_init = hp.pop("net_arch"), hp.pop("log_std_init")
    for env_id, zoo in _zoo().items():
        zoo = dict(zoo)
        assert zoo.pop("n_envs") == cfg["vec"]["n_envs"], env_id
        assert zoo.pop("policy") == "MlpPolicy"
        assert zoo.pop("n_timesteps") > 0
        normalize = ast.literal_eval(zoo.pop("normalize"))
        assert normalize == {"norm_obs": cfg["vec"]["normalize_obs"], "norm_reward": cfg["vec"]["normalize_reward"],
                             "clip_obs": cfg["vec"]["clip_obs"]}
        policy_kwargs = zoo.pop("policy_kwargs")
        assert policy_kwargs == f"dict(net_arch={net_arch}, log_std_init={log_std_init})"
        assert zoo == hp, env_id
