"""The -v1 ids: the extended observation and the body heading term, on top of the -v0 tasks."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import auv_gym
from auv_gym.config import TASK_VERSIONS, build_config


@pytest.mark.parametrize("env_id", [i for i in auv_gym.ENV_IDS if i.endswith("-v1")])
def test_v1_ids_are_the_v0_tasks_at_task_version_1(env_id: str) -> None:
    v0 = gym.make(env_id.replace("-v1", "-v0")).unwrapped
    v1 = gym.make(env_id).unwrapped
    assert v1.observation_space.shape == (27,) and v0.observation_space.shape == (17,)
    assert v1.config["reward"]["heading"] == "body" and v0.config["reward"]["heading"] == "course"
    assert {**v1.config, "observation": "base", "reward": v0.config["reward"]} == v0.config
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(v1)
    # same seed, same actions: the same dynamics; the first 17 components are the v0 observation
    a, _ = v0.reset(seed=3)
    b, _ = v1.reset(seed=3)
    assert np.array_equal(a, b[:17])
    for _ in range(30):
        act = np.array([0.4, -0.3], np.float32)
        a, *_ = v0.step(act)
        b, *_ = v1.step(act)
        assert np.array_equal(a, b[:17])
        assert np.all(np.abs(b) <= v1.observation_space.high)


def test_ext_names_and_values() -> None:
    env = gym.make("auv_gym/Tracking-v1")
    obs, _ = env.reset(seed=0)
    names = auv_gym.OBS_NAMES + auv_gym.EXT_NAMES
    o = dict(zip(names, obs.astype(np.float64), strict=True))
    # body-frame reference velocity: the inertial one rotated by -psi
    c, s = o["cos_psi"], o["sin_psi"]
    assert o["xd_dot_body_m_s"] == pytest.approx(c * o["xd_dot_m_s"] + s * o["yd_dot_m_s"], abs=1e-6)
    speed = np.hypot(o["xd_dot_m_s"], o["yd_dot_m_s"])
    assert o["cos_course_err"] == pytest.approx(o["xd_dot_body_m_s"] / speed, abs=1e-6)
    along = (o["xd_dot_m_s"] * o["x_e_m"] + o["yd_dot_m_s"] * o["y_e_m"]) / speed
    assert o["e_along_m"] == pytest.approx(along, abs=1e-6)


def test_user_reward_weights_keep_the_version_changes() -> None:
    env = gym.make("auv_gym/RandomTracking-v1", reward={"w_track": 2.0})
    assert env.unwrapped.config["reward"]["heading"] == "body"
    assert env.unwrapped.config["reward"]["w_track"] == 2.0
    assert env.observation_space.shape == (27,)
    assert gym.make("auv_gym/RandomTracking-v1", observation="base").observation_space.shape == (17,)


def test_the_body_heading_term_penalises_spinning() -> None:
    # hold a full left yaw moment with thrust: the hull spins while the course still follows
    # the reference roughly; the v1 heading term pays about half on average, the v0 term more
    def heading_reward(env_id: str) -> float:
        # lost_track_m 20: the spin drifts 5 m off the reference at step 195, and a finished
        # episode cannot be stepped on
        env = gym.make(env_id, reward={"w_track": 0.0, "w_effort": 0.0, "w_smooth": 0.0}, lost_track_m=20.0)
        env.reset(seed=1)
        total = 0.0
        for _ in range(200):
            _, r, *_ = env.step(np.array([0.5, 1.0], np.float32))
            total += float(r)
        return total / 200 / 0.2

    assert heading_reward("auv_gym/Tracking-v1") < 0.6


@pytest.mark.parametrize(("value", "exc"), [(6, ValueError), (-1, ValueError), ("1", TypeError), (True, TypeError)])
def test_invalid_task_version(value: object, exc: type) -> None:
    with pytest.raises(exc, match="task_version"):
        build_config(task_version=value)
    assert sorted(TASK_VERSIONS) == [0, 1, 2, 3, 4, 5]


V2_IDS = [i for i in auv_gym.ENV_IDS if i.endswith("-v2")]


def test_every_v0_id_has_a_v2_id() -> None:
    assert sorted(V2_IDS) == sorted(i.replace("-v0", "-v2") for i in auv_gym.ENV_IDS if i.endswith("-v0"))
    assert len(V2_IDS) == 6


@pytest.mark.parametrize("env_id", V2_IDS)
def test_v2_ids_are_the_v1_tasks_with_portable_numerics(env_id: str) -> None:
    v1 = gym.make(env_id.replace("-v2", "-v1")).unwrapped
    v2 = gym.make(env_id).unwrapped
    assert v2.config["numerics"] == "portable" and v1.config["numerics"] == "legacy"
    assert {**v2.config, "numerics": "legacy"} == v1.config
    assert v2.observation_space == v1.observation_space and v2.action_space == v1.action_space
    assert gym.spec(env_id).max_episode_steps == gym.spec(env_id.replace("-v2", "-v1")).max_episode_steps
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(v2)
    # the same task: the same seed gives the same episode to rounding (the numerics change
    # the last bits of the random reference and start only)
    a, _ = v1.reset(seed=5)
    b, _ = v2.reset(seed=5)
    assert np.allclose(a, b, rtol=1e-5, atol=1e-5)
    for _ in range(40):
        act = np.array([0.4, -0.3], np.float32)
        a, ra, *_ = v1.step(act)
        b, rb, *_ = v2.step(act)
        assert np.allclose(a, b, rtol=1e-4, atol=1e-4) and abs(ra - rb) < 1e-6


def test_v2_vector_env_is_deterministic_and_matches_single_envs() -> None:
    n = 11
    venv = gym.make_vec("auv_gym/RandomTracking-v2", num_envs=n, vectorization_mode="vector_entry_point")
    again = gym.make_vec("auv_gym/RandomTracking-v2", num_envs=n, vectorization_mode="vector_entry_point",
                         num_threads=2)
    singles = [gym.make("auv_gym/RandomTracking-v2") for _ in range(n)]
    obs, _ = venv.reset(seed=list(range(n)))
    obs2, _ = again.reset(seed=list(range(n)))
    assert np.array_equal(obs, obs2)
    for i, s in enumerate(singles):
        o, _ = s.reset(seed=i)
        assert np.array_equal(o, obs[i])
    rng = np.random.default_rng(0)
    for _ in range(60):
        act = rng.uniform(-1, 1, size=(n, 2)).astype(np.float32)
        o1, r1, t1, u1, _ = venv.step(act)
        o2, r2, t2, u2, _ = again.step(act)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(t1, t2)
        for i, s in enumerate(singles):
            if not (t1[i] or u1[i]):
                o, r, *_ = s.step(act[i])
                assert np.array_equal(o, o1[i]) and r == r1[i]
    venv.close()
    again.close()


def test_v2_reference_accessor_is_the_step_reference() -> None:
    # the reference the env reports (the kernel's) is the one the step tracks, to the bit:
    # the info's tracking errors are p - p_d with p_d from it
    env = gym.make("auv_gym/RandomTracking-v2").unwrapped
    env.reset(seed=3)
    for _ in range(10):
        _, _, _, _, info = env.step(np.array([0.2, 0.1], np.float32))
        ref, s = env.reference(), env.state
        assert info["x_e"] == s[0] - ref[0] and info["y_e"] == s[1] - ref[1]


def _dr_rollout(n: int, threads: int, version: int) -> list[np.ndarray]:
    from auv_gym.envs.vector import TrackingVectorEnv

    kw = {**auv_gym.PRESETS["auv_gym/RandomTrackingDR-v1"], "task_version": version, "horizon_s": 1.0}
    env = TrackingVectorEnv(n, num_threads=threads, **kw)
    obs, _ = env.reset(seed=[100 + i for i in range(n)])
    rng = np.random.default_rng(5)
    acts = rng.uniform(-1.2, 1.2, (30, 7, 2)).astype(np.float32)
    out = [obs[:1].copy()]
    for k in range(30):
        obs, rew, term, trunc, _ = env.step(acts[k, :n])
        out += [obs[:1].copy(), rew[:1].copy(), term[:1].copy(), trunc[:1].copy()]
    env.close()
    return out


def test_v2_dr_rollouts_do_not_depend_on_the_batch_size_or_threads() -> None:
    want = _dr_rollout(1, 1, 2)
    for n, threads in [(7, 1), (7, 2)]:
        got = _dr_rollout(n, threads, 2)
        assert all(np.array_equal(a, b) for a, b in zip(want, got, strict=True)), (n, threads)
    # and v1's DR path is a different one (std's functions): it agrees to float32 rounding
    v1 = _dr_rollout(1, 1, 1)
    assert np.allclose(v1[0], want[0], atol=1e-5)


def test_invalid_observation_and_heading_are_rejected() -> None:
    with pytest.raises(ValueError, match="observation"):
        build_config(observation="wide")
    with pytest.raises(TypeError, match="observation must be a string"):
        build_config(observation=1)
    with pytest.raises(ValueError, match="heading"):
        build_config(reward={"heading": "stern"})


def test_numerics_is_a_keyword_and_task_version_2_is_v1_with_portable_numerics() -> None:
    """``numerics`` is a keyword like every other configuration key; a v1 task with
    ``numerics="portable"`` is the v2 task, and a bad value names the field and the allowed ones."""
    v1 = {k: v for k, v in auv_gym.PRESETS["auv_gym/RandomTrackingDR-v1"].items() if k != "task_version"}
    assert build_config(**v1, task_version=1, numerics="portable") == build_config(**v1, task_version=2)
    assert build_config(**v1, task_version=1)["numerics"] == "legacy"
    with pytest.raises(ValueError, match=r"numerics.*`legacy` or `portable`"):
        build_config(numerics="fast")
    with pytest.raises(TypeError, match="numerics must be a string"):
        build_config(numerics=2)
