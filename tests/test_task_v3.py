"""Task version 3 (the -v3 ids): the -v2 task with the integral observation (issue 17)."""

from __future__ import annotations

import copy
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import auv_gym
from auv_gym.config import TASK_VERSIONS, build_config
from auv_gym.envs.vector import TrackingVectorEnv

V3_IDS = [i for i in auv_gym.ENV_IDS if i.endswith("-v3")]
E_SURGE, E_SWAY = auv_gym.OBS_NAMES.index("e_surge_m"), auv_gym.OBS_NAMES.index("e_sway_m")
DT = 0.05
CLAMP, ACTIVE = 2.0, 1.0


class Integral:
    """The integral observation recomputed from the observed body-frame error (the spec in
    ``auv_gym.envs.tracking.TrackingEnv``'s docstring), env by env."""

    def __init__(self, obs: np.ndarray) -> None:
        self.i = np.zeros((len(obs), 2))
        self.prev = obs[:, [E_SURGE, E_SWAY]].astype(np.float64)

    def reset_rows(self, rows: np.ndarray, obs: np.ndarray) -> None:
        self.i[rows] = 0.0
        self.prev[rows] = obs[rows][:, [E_SURGE, E_SWAY]]

    def step(self, obs: np.ndarray) -> np.ndarray:
        e = obs[:, [E_SURGE, E_SWAY]].astype(np.float64)
        near = e[:, 0] ** 2 + e[:, 1] ** 2 <= ACTIVE**2
        self.i = np.where(near[:, None], np.clip(self.i + DT * e, -CLAMP, CLAMP), self.i)
        out = np.concatenate([self.i, self.prev], 1).astype(np.float32)
        self.prev = e
        return out


def test_every_v0_id_has_a_v3_id_at_task_version_3() -> None:
    assert sorted(V3_IDS) == sorted(i.replace("-v0", "-v3") for i in auv_gym.ENV_IDS if i.endswith("-v0"))
    assert len(auv_gym.ENV_IDS) == 26  # and RandomTrackingDR-v4 and -v5 (tests/test_task_v4.py, test_task_v5.py)
    assert TASK_VERSIONS[3] == {**TASK_VERSIONS[2], "observation": "integral",
                                "reward": {"heading": "body", "w_fine": 0.5, "fine_scale_m": 0.05}}
    assert auv_gym.INT_NAMES == ("i_surge_m_s", "i_sway_m_s", "e_surge_prev_m", "e_sway_prev_m")


@pytest.mark.parametrize("env_id", V3_IDS)
def test_v3_ids_are_the_v2_tasks_with_four_more_components(env_id: str) -> None:
    v2 = gym.make(env_id.replace("-v3", "-v2")).unwrapped
    v3 = gym.make(env_id).unwrapped
    assert v3.observation_space.shape == (31,)
    assert {**v3.config, "observation": "extended", "reward": v2.config["reward"]} == v2.config
    assert v3.config["reward"] == {**v2.config["reward"], "w_fine": 0.5, "fine_scale_m": 0.05}
    assert v3.reward_bounds[1] == pytest.approx(v2.reward_bounds[1] + 0.5)
    assert np.array_equal(v3.observation_space.high[:27], v2.observation_space.high)
    assert np.array_equal(v3.observation_space.high[27:29], [CLAMP, CLAMP])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(v3)
    a, _ = v2.reset(seed=7)
    b, _ = v3.reset(seed=7)
    assert np.array_equal(a, b[:27])
    rec = Integral(b[None])
    assert np.array_equal(b[27:], [0.0, 0.0, b[E_SURGE], b[E_SWAY]])
    rng = np.random.default_rng(1)
    for _ in range(120):
        act = rng.uniform(-1, 1, 2).astype(np.float32)
        a, ra, ta, ua, _ = v2.step(act)
        b, rb, tb, ub, _ = v3.step(act)
        # the same dynamics and first 27 components, to the bit; the reward adds the fine term
        assert np.array_equal(a, b[:27]) and (ta, ua) == (tb, ub)
        e = float(np.hypot(*v3.state[:2] - v3.reference()[:2]))
        assert rb - ra == pytest.approx(0.5 * np.exp(-e / 0.05), rel=1e-12, abs=1e-12)
        assert np.array_equal(b[27:], rec.step(b[None])[0])
        assert v3.observation_space.contains(b)
        if tb or ub:
            break


def test_the_integral_winds_up_to_its_clamp_only_near_the_reference() -> None:
    # a vehicle held 0.4 m off a line at rest: the integral grows by dt * e per step up to
    # the clamp; 3 m off it does not grow at all
    for offset, grows in ((0.4, True), (3.0, False)):
        env = gym.make("auv_gym/Tracking-v3", trajectory={"kind": "line", "x0_m": 0.0, "y0_m": 0.0, "speed_m_s": 0.0},
                       init={"kind": "fixed", "x_m": 0.0, "y_m": offset}, disturbance="none").unwrapped
        obs, _ = env.reset(seed=0)
        for _ in range(200):
            obs, *_ = env.step(np.zeros(2, np.float32))
        if grows:
            assert obs[28] == pytest.approx(CLAMP) and obs[27] == 0.0
        else:
            assert obs[27] == 0.0 and obs[28] == 0.0


def test_v3_vector_env_autoresets_the_integral_and_matches_the_recomputation() -> None:
    n = 6
    env = TrackingVectorEnv(n, **{**auv_gym.PRESETS["auv_gym/RandomTrackingDR-v3"], "horizon_s": 2.0})
    obs, _ = env.reset(seed=list(range(n)))
    rec = Integral(obs)
    rng = np.random.default_rng(3)
    resets = 0
    for _ in range(100):
        act = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        prev_done = getattr(env, "_last_done", np.zeros(n, bool))
        obs, _, term, trunc, _ = env.step(act)
        # next-step autoreset: a done env's next step is its reset observation
        want = rec.step(obs)
        if prev_done.any():
            rec.reset_rows(prev_done, obs)
            want[prev_done] = np.concatenate([np.zeros((prev_done.sum(), 2)), obs[prev_done][:, [E_SURGE, E_SWAY]]],
                                             1).astype(np.float32)
            resets += int(prev_done.sum())
        # under observation noise the integral is of the observed (noisy) error
        assert np.array_equal(obs[:, 27:31], want)
        env._last_done = term | trunc
    assert resets >= n
    env.close()


def test_v3_state_is_copied_and_pickled_with_the_integral() -> None:
    env = gym.make("auv_gym/RandomTracking-v3").unwrapped
    env.reset(seed=11)
    for _ in range(60):
        env.step(np.array([0.5, 0.1], np.float32))
    twin, clone = copy.deepcopy(env), pickle.loads(pickle.dumps(env))
    for _ in range(20):
        a = np.array([0.2, -0.4], np.float32)
        o, *_ = env.step(a)
        assert np.array_equal(twin.step(a)[0], o) and np.array_equal(clone.step(a)[0], o)
    assert np.any(o[27:29] != 0.0)


def test_v3_does_not_depend_on_the_batch_size_or_threads() -> None:
    def run(n: int, threads: int) -> np.ndarray:
        env = TrackingVectorEnv(n, num_threads=threads, **auv_gym.PRESETS["auv_gym/RandomTrackingDR-v3"])
        obs, _ = env.reset(seed=[40 + i for i in range(n)])
        rng = np.random.default_rng(8)
        rows = [obs[:1].copy()]
        for _ in range(50):
            obs, *_ = env.step(rng.uniform(-1, 1, (9, 2)).astype(np.float32)[:n])
            rows.append(obs[:1].copy())
        env.close()
        return np.concatenate(rows)

    want = run(1, 1)
    assert np.array_equal(run(9, 1), want) and np.array_equal(run(9, 2), want)


def test_observation_keyword_takes_integral() -> None:
    assert build_config(observation="integral")["observation"] == "integral"
    assert gym.make("auv_gym/Tracking-v0", observation="integral").observation_space.shape == (31,)
    with pytest.raises(ValueError, match="'integral' \\(31\\)"):
        build_config(observation="integrated")
