"""Task version 5 (``auv_gym/RandomTrackingDR-v5``): version 4 with the single-precision normals
of the randomisation (``normals = "single"``, issue 16).

What v5 shares with v4, as measured here: the configuration but for ``normals``, the spaces,
the episode settings drawn at reset (context, start, reference: the true state at reset is v4's
bit for bit), and which words feed which normal. Each normal pair is
``auv_core::fastmath::box_muller32`` of the two words where v4 takes
``fastmath::box_muller(1 - w1 2^-32, w2 2^-32)``: the same uniforms to 31 and 24 bits, in single
precision, so v5's normals are v4's to within ``1e-6`` (``1e-4`` at the smallest radii) and not
bit for bit, and its rollouts start as v4's and drift apart as rounding differences grow."""

from __future__ import annotations

import copy
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from rollouts import clone_mid_episode, rollout, vector_stream

import auv_gym
from auv_gym.config import TASK_VERSIONS, build_config
from auv_gym.envs.vector import TrackingVectorEnv
from auv_gym.randomization import PRESETS as RANDOMIZATION_PRESETS

DR4 = "auv_gym/RandomTrackingDR-v4"
DR5 = "auv_gym/RandomTrackingDR-v5"


def test_version_5_is_version_4_with_single_normals_and_only_dr_has_an_id() -> None:
    assert TASK_VERSIONS[5] == {**TASK_VERSIONS[4], "normals": "single"}
    assert [i for i in auv_gym.ENV_IDS if i.endswith("-v5")] == [DR5]
    assert auv_gym.PRESETS[DR5] == {**auv_gym.PRESETS[DR4], "task_version": 5}
    assert DR5 in gym.registry and gym.spec(DR5).max_episode_steps == gym.spec(DR4).max_episode_steps
    assert build_config(task_version=5)["normals"] == "single"
    # the default is not written: older configurations' JSON is what it was
    for version in range(5):
        assert "normals" not in build_config(task_version=version)
    assert build_config(task_version=4, normals="double") == build_config(task_version=4)
    assert build_config(task_version=4, normals="single") == build_config(task_version=5)


def test_dr_v5_is_the_v4_task_with_the_same_episode_settings() -> None:
    v4 = gym.make(DR4).unwrapped
    v5 = gym.make(DR5).unwrapped
    assert {**v5.config, "normals": "double"} == {**v4.config, "normals": "double"}
    assert "normals" not in v4.config and v5.config["normals"] == "single"
    assert v5.observation_space == v4.observation_space and v5.action_space == v4.action_space
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(v5)
    # the episode settings come from the episode stream, as in v4: the context (scales,
    # current, actuator), the reference and the true state at reset are v4's bit for bit
    # (a randomization dict replaces the id's, so the "dr" preset is merged in)
    dr = {**RANDOMIZATION_PRESETS["dr"], "context": "info"}
    c4 = gym.make(DR4, randomization=dr).unwrapped
    c5 = gym.make(DR5, randomization=dr).unwrapped
    for seed in range(5):
        o4, i4 = c4.reset(seed=seed)
        o5, i5 = c5.reset(seed=seed)
        assert np.array_equal(i4["context"], i5["context"])
        assert np.array_equal(c4.state, c5.state) and c4.trajectory() == c5.trajectory()
        # the reset's observation noise is a normal of the single-precision kind already
        assert not np.array_equal(o4, o5)
    a, _ = rollout(DR4)
    b, _ = rollout(DR5)
    assert a.shape[1:] == b.shape[1:] and not np.array_equal(a[0], b[0])


#: The observation noise of the ``dr`` preset: (x, y), (psi, u), (v, r) are its three pairs.
HEADING_STD, VEL_STD, YAW_RATE_STD = 0.01, 0.01, 0.005


def _reset_noise(env_id: str, seed: int) -> np.ndarray:
    """The normals of the reset's noise pairs (psi, u) and (v, r), read back from the observation
    (``cos_psi``, ``sin_psi``, ``u``, ``v``, ``r``) and the true state: within about 1e-5."""
    env = gym.make(env_id).unwrapped
    obs, _ = env.reset(seed=seed)
    s = env.state
    psi = np.arctan2(float(obs[3]), float(obs[2]))
    return np.array([(psi - s[2]) / HEADING_STD, (obs[4] - s[3]) / VEL_STD,
                     (obs[5] - s[4]) / VEL_STD, (obs[6] - s[5]) / YAW_RATE_STD])


def test_dr_v5_noise_pairs_are_v4s_to_single_precision() -> None:
    """The same words feed the same pairs, and v5's uniforms are v4's to 31 and 24 bits: each
    normal of the reset's noise is v4's to within what the float32 observation resolves."""
    worst = 0.0
    for seed in range(10):
        n4, n5 = _reset_noise(DR4, seed), _reset_noise(DR5, seed)
        np.testing.assert_allclose(n5, n4, rtol=0, atol=1e-4)
        worst = max(worst, float(np.max(np.abs(n5 - n4))))
    # and not bit for bit
    assert worst > 0.0


@pytest.mark.parametrize("family", ["Tracking", "PaperLine", "PaperCircle", "PaperLineDisturbed", "RandomTracking"])
def test_without_normals_within_episodes_version_5_is_version_4_bit_for_bit(family: str) -> None:
    a, ra = rollout(f"auv_gym/{family}-v3", task_version=4)
    b, rb = rollout(f"auv_gym/{family}-v3", task_version=5)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)
    # and a randomisation that draws only per episode: its normals (the parameter scales of the
    # "normal" kind) come from the episode stream, which v5 leaves as v4 draws it
    rz = {"params": {"m_kg": {"kind": "normal", "std": 0.1, "clip": 0.3},
                     "xu_kg_s": {"kind": "uniform", "lo": 0.8, "hi": 1.2}},
          "current": {"kind": "random", "speed_m_s": [0.0, 0.2], "direction_rad": [-3.0, 3.0]},
          "actuator": {"lag_tau_s": 0.1, "delay_steps": 1}}
    a, ra = rollout(f"auv_gym/{family}-v3", randomization=rz, task_version=4)
    b, rb = rollout(f"auv_gym/{family}-v3", randomization=rz, task_version=5)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)


def test_dr_v5_same_seed_twice_is_bit_identical() -> None:
    a, ra = rollout(DR5, steps=700)
    b, rb = rollout(DR5, steps=700)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)
    c, _ = rollout(DR5, steps=700, seed=4)
    assert not np.array_equal(a[0], c[0])


def test_dr_v5_rollouts_do_not_depend_on_batch_size_or_threads() -> None:
    want = vector_stream(DR5, 37, 1)
    for n, threads in [(37, 2), (300, 2), (5, 1)]:
        got = vector_stream(DR5, n, threads)
        m = min(n, 37)
        assert np.array_equal(got[:, :m], want[:, :m]), (n, threads)


def test_dr_v5_vector_rows_are_the_single_envs_bit_for_bit() -> None:
    n, steps = 6, 80
    envs = gym.make_vec(DR5, num_envs=n, vectorization_mode="vector_entry_point", horizon_s=2.0)
    assert isinstance(envs.unwrapped, TrackingVectorEnv)
    singles = [gym.make(DR5, horizon_s=2.0) for _ in range(n)]
    obs, _ = envs.reset(seed=100)
    for i, env in enumerate(singles):
        o, _ = env.reset(seed=100 + i)
        assert o.tobytes() == obs[i].tobytes()
    rng = np.random.default_rng(5)
    ended = np.zeros(n, dtype=bool)  # next-step autoreset: the step after an end is a reset
    resets = 0
    for _ in range(steps):
        a = rng.uniform(-1, 1, size=(n, 2)).astype(np.float32)
        obs, rew, term, trunc, _ = envs.step(a)
        for i, env in enumerate(singles):
            if ended[i]:
                o, _ = env.reset()
                resets += 1
                assert o.tobytes() == obs[i].tobytes()
                continue
            o, r, te, tr, _ = env.step(a[i])
            assert o.tobytes() == obs[i].tobytes() and float(r) == float(rew[i]) and (te, tr) == (term[i], trunc[i])
        ended = term | trunc
    assert resets >= n  # every row went through an autoreset (the episodes are 40 steps)
    envs.close()


@pytest.mark.parametrize("clone", [lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy],
                         ids=["pickle", "deepcopy"])
def test_dr_v5_clone_mid_episode_continues_bit_for_bit(clone) -> None:
    env, twin, pairs = clone_mid_episode(DR5, clone)
    assert twin.config == env.config and twin.config["normals"] == "single"
    for x, y in pairs:
        assert np.array_equal(x[0], y[0]) and x[1:4] == y[1:4]


@pytest.mark.parametrize(("value", "exc", "match"), [
    (3, TypeError, "normals must be a string"),
    ("half", ValueError, "invalid normals.*half.*double.*single"),
])
def test_bad_normals_are_named(value: object, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        build_config(task_version=5, normals=value)
    with pytest.raises(exc, match=match):
        gym.make(DR4, normals=value)


def test_single_normals_need_the_counter_streams() -> None:
    with pytest.raises(ValueError, match="invalid normals = single: needs streams = 'counter'"):
        build_config(task_version=3, normals="single")
    with pytest.raises(ValueError, match="normals"):
        gym.make(DR5, streams="per_env")
    # the per-env streams keep the double-precision normals, written or not
    assert build_config(task_version=3, normals="double") == build_config(task_version=3)
