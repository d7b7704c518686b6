"""Task version 4 (``auv_gym/RandomTrackingDR-v4``): version 3 with the counter-based random
streams of the randomisation (issue 16)."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from rollouts import clone_mid_episode, rollout, vector_stream

import auv_gym
from auv_gym.config import TASK_VERSIONS, build_config
from auv_gym.randomization import PRESETS as RANDOMIZATION_PRESETS

DR4 = "auv_gym/RandomTrackingDR-v4"


def test_version_4_is_version_3_with_counter_streams_and_only_dr_has_an_id() -> None:
    assert TASK_VERSIONS[4] == {**TASK_VERSIONS[3], "streams": "counter"}
    assert [i for i in auv_gym.ENV_IDS if i.endswith("-v4")] == [DR4]
    assert auv_gym.PRESETS[DR4] == {**auv_gym.PRESETS["auv_gym/RandomTrackingDR-v3"], "task_version": 4}
    assert build_config(task_version=4)["streams"] == "counter"
    # the default is not written: older configurations' JSON is what it was
    assert "streams" not in build_config(task_version=3)
    assert build_config(task_version=3, streams="per_env") == build_config(task_version=3)


def test_dr_v4_is_the_v3_task_with_other_draws() -> None:
    v3 = gym.make("auv_gym/RandomTrackingDR-v3").unwrapped
    v4 = gym.make(DR4).unwrapped
    assert {**v4.config, "streams": "per_env"} == {**v3.config, "streams": "per_env"}
    assert v4.observation_space == v3.observation_space and v4.action_space == v3.action_space
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(v4)
    a, _ = rollout("auv_gym/RandomTrackingDR-v3")
    b, _ = rollout(DR4)
    # the reset's observation noise is drawn from the new streams already
    assert a.shape[1:] == b.shape[1:] and not np.array_equal(a[0], b[0])
    # the episode's settings come from the same episode stream (the key is drawn after them):
    # the context (scales, current, actuator) of each episode is v3's
    # (a `randomization` argument replaces the preset, so the preset is merged in: with
    # `{"context": "info"}` alone the randomisation is off and every context the defaults)
    dr = {**RANDOMIZATION_PRESETS["dr"], "context": "info"}
    c3 = gym.make("auv_gym/RandomTrackingDR-v3", randomization=dr).unwrapped
    c4 = gym.make(DR4, randomization=dr).unwrapped
    contexts = []
    for seed in range(5):
        _, i3 = c3.reset(seed=seed)
        _, i4 = c4.reset(seed=seed)
        assert np.array_equal(i3["context"], i4["context"])
        contexts.append(i4["context"])
    # the episodes are randomised: their contexts differ
    assert len({c.tobytes() for c in contexts}) == len(contexts)


@pytest.mark.parametrize("family", ["Tracking", "PaperLine", "PaperCircle", "PaperLineDisturbed", "RandomTracking"])
def test_without_draws_within_episodes_version_4_is_version_3_bit_for_bit(family: str) -> None:
    a, ra = rollout(f"auv_gym/{family}-v3")
    b, rb = rollout(f"auv_gym/{family}-v3", task_version=4)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)
    # and a randomisation that draws only per episode (parameter scaling, constant current)
    rz = {"params": {"m_kg": {"kind": "uniform", "lo": 0.9, "hi": 1.1}},
          "current": {"kind": "random", "speed_m_s": [0.0, 0.2], "direction_rad": [-3.0, 3.0]}}
    a, ra = rollout(f"auv_gym/{family}-v3", randomization=rz)
    b, rb = rollout(f"auv_gym/{family}-v3", randomization=rz, task_version=4)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)


def test_dr_v4_rollouts_do_not_depend_on_batch_size_or_threads() -> None:
    want = vector_stream(DR4, 37, 1)
    for n, threads in [(37, 2), (300, 2), (5, 1)]:
        got = vector_stream(DR4, n, threads)
        m = min(n, 37)
        assert np.array_equal(got[:, :m], want[:, :m]), (n, threads)


def test_dr_v4_pickle_mid_episode_continues_bit_for_bit() -> None:
    _, _, pairs = clone_mid_episode(DR4, lambda e: pickle.loads(pickle.dumps(e)))
    for x, y in pairs:
        assert np.array_equal(x[0], y[0]) and x[1:4] == y[1:4]


@pytest.mark.parametrize(("value", "exc", "match"), [
    (3, TypeError, "streams must be a string"),
    ("buffered", ValueError, "invalid streams.*per_env.*counter"),
])
def test_bad_streams_are_named(value: object, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        build_config(task_version=4, streams=value)


def test_counter_streams_need_the_portable_numerics() -> None:
    with pytest.raises(ValueError, match="invalid streams = counter: needs numerics = 'portable'"):
        build_config(task_version=1, streams="counter")
    with pytest.raises(ValueError, match="streams"):
        gym.make(DR4, numerics="legacy")
