"""The RLlib recipe (docs/rllib.md): PPO on auv_gym/RandomTracking-v1 with two env runners on
the native vector env, scored by ``auv-gym bench`` through the checkpoint adapter."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("ray.rllib")

import ray

from auv_gym.cli import main


@pytest.mark.slow
def test_rllib_ppo_trains_on_the_native_vector_env_and_bench_scores_it(tmp_path, monkeypatch, capsys) -> None:
    from auv_gym.distributed.ray_backend import init_ray, pin_loopback
    from auv_gym.distributed.rllib import CHECKPOINT_ENV, policy_from_checkpoint, ppo_config

    monkeypatch.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    pin_loopback()
    assert init_ray(num_cpus=2)
    try:
        algo = ppo_config(num_env_runners=2, num_envs_per_env_runner=4, train_batch_size=1000).build_algo()
        envs = algo.env_runner_group.foreach_env_runner(lambda er: (type(er.env.unwrapped).__name__, er.num_envs),
                                                        local_env_runner=False)
        assert envs == [("TrackingVectorEnv", 4), ("TrackingVectorEnv", 4)]  # native batches, 2 runners
        for _ in range(2):
            result = algo.train()
        assert result["env_runners"]["num_env_steps_sampled_lifetime"] >= 2000
        ckpt = algo.save(str(tmp_path / "ckpt")).checkpoint.path
        obs = np.random.default_rng(0).normal(size=(5, 27)).astype(np.float32)
        import torch
        from ray.rllib.core.columns import Columns

        with torch.no_grad():
            live = algo.get_module().forward_inference({Columns.OBS: torch.as_tensor(obs)})
        live_mean = np.clip(live[Columns.ACTION_DIST_INPUTS].numpy()[:, :2], -1, 1)
        algo.stop()
    finally:
        ray.shutdown()
    pol = policy_from_checkpoint(ckpt)
    assert pol.observation_space.shape == (27,)
    np.testing.assert_array_equal(pol.predict(obs)[0], live_mean.astype(np.float32))  # the trained weights
    monkeypatch.setenv(CHECKPOINT_ENV, ckpt)
    spec = "auv_gym.distributed.rllib:checkpoint_policy"
    assert main(["bench", "--policy", spec, "--scenarios", "circle_calm", "--episodes", "2", "--no-plots",
                 "--no-progress", "--out", str(tmp_path / "bench")]) == 0
    capsys.readouterr()
    res = json.loads((tmp_path / "bench" / "results.json").read_text())
    score = res["scores"][spec]["suite_score"]
    assert math.isfinite(score) and score > 0
    assert len(res["episodes"][spec]["circle_calm"]) == 2


def test_the_adapter_names_a_missing_checkpoint(tmp_path, monkeypatch) -> None:
    from auv_gym.distributed.rllib import CHECKPOINT_ENV, checkpoint_policy, policy_from_checkpoint

    with pytest.raises(ValueError, match="does not exist"):
        policy_from_checkpoint(tmp_path / "nope")
    with pytest.raises(ValueError, match="not an RLlib checkpoint"):
        policy_from_checkpoint(tmp_path)
    monkeypatch.delenv(CHECKPOINT_ENV, raising=False)
    with pytest.raises(ValueError, match=CHECKPOINT_ENV):
        type(checkpoint_policy)().predict(np.zeros((1, 27), np.float32))
