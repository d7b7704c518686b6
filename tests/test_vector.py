"""The native vector env against gymnasium's SyncVectorEnv over the single env, bit for bit,
and its own API: spaces, seeding, threads, copies, errors, rendering, batched evaluation."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import auv_gym
from auv_gym.envs.vector import EVAL_NAMES, RECORD_NAMES, TrackingVectorEnv

# Short episodes and a tight lost-track distance, so that truncations, terminations and
# autoresets all happen within a few dozen steps.
SHORT = {"horizon_s": 0.6, "lost_track_m": 1.2}


def _same(a: object, b: object, where: str) -> None:
    """Bit-for-bit equality of two step/reset outputs (arrays: dtype, shape and bytes)."""
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{k}]")
    elif isinstance(a, dict):
        assert isinstance(b, dict), where
        assert set(a) == set(b), f"{where}: keys {sorted(set(a) ^ set(b))}"
        for k in a:
            _same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, np.ndarray) and a.dtype == object:
        assert isinstance(b, np.ndarray) and b.dtype == object and a.shape == b.shape, where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if x is None or y is None:
                assert x is None and y is None, f"{where}[{i}]"
            else:
                _same(x, y, f"{where}[{i}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), where
        assert a.dtype == b.dtype and a.shape == b.shape, f"{where}: {a.dtype}{a.shape} vs {b.dtype}{b.shape}"
        assert a.tobytes() == b.tobytes(), f"{where}: {a} vs {b}"
    else:
        assert a == b, where


def _pair(env_id: str, n: int, mode: AutoresetMode, **kwargs):
    native = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kwargs)
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode},
                        **kwargs)
    return native, sync


def _compare_across_resets(native, sync, n: int, seeds: list, steps: int, amplitude: float, rng_seed: int) -> int:
    """Resets both with each of `seeds`, then steps both `steps` times with the same random
    actions in [-amplitude, amplitude] (beyond the bounds too: clipped in Rust in both),
    asserting bit-identical results; returns how many episodes ended."""
    rng = np.random.default_rng(rng_seed)
    ended = 0
    for phase, seed in enumerate(seeds):
        _same(native.reset(seed=seed), sync.reset(seed=seed), f"reset {phase}")
        for k in range(steps):
            a = rng.uniform(-amplitude, amplitude, size=(n, 2)).astype(np.float32)
            got, want = native.step(a), sync.step(a)
            _same(got, want, f"phase {phase} step {k}")
            ended += int(np.sum(got[2] | got[3]))
    return ended


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id", auv_gym.ENV_IDS)
def test_bit_identical_to_sync_vector_env_across_autoresets(env_id: str, mode: AutoresetMode) -> None:
    n = 5
    native, sync = _pair(env_id, n, mode, **SHORT)
    assert isinstance(native.unwrapped, TrackingVectorEnv)
    ended = _compare_across_resets(native, sync, n, [42, None, [3, None, 5, None, 11]], 40, 1.3, 7)
    assert ended > 10  # the comparison went through many autoresets
    native.close()
    sync.close()


def test_reset_mask_and_disabled_autoreset_match_sync() -> None:
    native, sync = _pair("auv_gym/RandomTracking-v0", 4, AutoresetMode.DISABLED, **SHORT)
    _same(native.reset(seed=1), sync.reset(seed=1), "reset")
    rng = np.random.default_rng(0)
    for k in range(30):
        a = rng.uniform(-1, 1, size=(4, 2))
        got, want = native.step(a), sync.step(a)
        _same(got, want, f"step {k}")
        done = got[2] | got[3]
        if done.any():
            _same(native.reset(options={"reset_mask": done.copy()}), sync.reset(options={"reset_mask": done.copy()}),
                  f"masked reset {k}")


def test_max_episode_steps_truncates_like_time_limit() -> None:
    native, sync = _pair("auv_gym/Tracking-v0", 3, AutoresetMode.NEXT_STEP, max_episode_steps=4)
    _same(native.reset(seed=0), sync.reset(seed=0), "reset")
    for k in range(12):
        a = np.zeros((3, 2), dtype=np.float32)
        _same(native.step(a), sync.step(a), f"step {k}")


def test_sub_env_i_is_the_single_env_reset_with_seed_plus_i() -> None:
    venv = TrackingVectorEnv(6, trajectory="random", disturbance="random")
    obs, _ = venv.reset(seed=100)
    trajs = venv.call("trajectory")
    for i in range(6):
        single = auv_gym.TrackingEnv(trajectory="random", disturbance="random")
        o, _ = single.reset(seed=100 + i)
        assert o.tobytes() == obs[i].tobytes()
        assert single.trajectory() == trajs[i]
    # each sub-env has its own stream: the next unseeded episodes differ between sub-envs
    venv.reset()
    again = venv.call("trajectory")
    assert again != trajs and again[0] != again[1]


def test_results_do_not_depend_on_batch_size_or_threads() -> None:
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1, 1, size=(60, 300, 2))
    outs = []
    for n, threads in [(300, 1), (300, 2), (77, 2)]:
        venv = TrackingVectorEnv(n, num_threads=threads, **SHORT)
        obs, _ = venv.reset(seed=9)
        rows = [obs[:77].copy()]
        for a in actions:
            o, r, te, tr, info = venv.step(a[:n])
            rows.append(np.concatenate([o[:77].ravel().view(np.uint32), r[:77].view(np.uint32),
                                        info["pos_error"][:77].view(np.uint32), te[:77], tr[:77]]))
        outs.append(rows)
        assert venv.num_threads == threads
    for other in outs[1:]:
        for a, b in zip(outs[0], other, strict=True):
            assert a.tobytes() == b.tobytes()


def test_copy_flag() -> None:
    fresh = TrackingVectorEnv(3)
    views = TrackingVectorEnv(3, copy=False)
    fresh.reset(seed=0)
    views.reset(seed=0)
    a = np.full((3, 2), 0.3)
    o1, r1, *_, i1 = fresh.step(a)
    o2, r2, *_, i2 = fresh.step(a)
    assert not np.shares_memory(o1, o2) and not np.shares_memory(i1["t"], i2["t"])
    assert i1["t"][0] == pytest.approx(0.05) and i2["t"][0] == pytest.approx(0.1)
    # arrays handed out are recycled only once nobody holds them: held ones never change
    kept = (o1.copy(), i1["t"].copy(), r1.copy())
    part = i2["pos_error"][:2]
    for _ in range(12):
        fresh.step(a)
    assert o1.tobytes() == kept[0].tobytes() and i1["t"].tobytes() == kept[1].tobytes()
    assert r1.tobytes() == kept[2].tobytes() and np.array_equal(part, i2["pos_error"][:2])
    v1, *_, j1 = views.step(a)
    v2, *_, j2 = views.step(a)
    assert np.shares_memory(v1, v2) and j1["t"] is not None and np.shares_memory(j1["t"], j2["t"])
    assert v2.tobytes() == o2.tobytes()
    with pytest.raises(ValueError, match="read-only"):
        j2["_t"][0] = False


def test_spaces_metadata_and_observations_in_space() -> None:
    venv = gym.make_vec("auv_gym/RandomTracking-v0", num_envs=16, vectorization_mode="vector_entry_point")
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_space.shape == (16, 17) and venv.action_space.shape == (16, 2)
    assert venv.single_observation_space == gym.make("auv_gym/RandomTracking-v0").observation_space
    venv.action_space.seed(0)
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    lo, hi = venv.unwrapped.reward_bounds
    for _ in range(700):
        obs, rew, *_ = venv.step(venv.action_space.sample())
        assert venv.observation_space.contains(obs)
        assert np.all((lo <= rew) & (rew <= hi))


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"num_envs": 0}, ValueError, "num_envs"),
        ({"num_envs": 2.0}, TypeError, "num_envs"),
        ({"num_threads": 0}, ValueError, "num_threads"),
        ({"autoreset_mode": "sometimes"}, ValueError, "autoreset_mode"),
        ({"copy": "yes"}, TypeError, "copy"),
        ({"render_mode": "human"}, ValueError, "render_mode"),
        ({"max_episode_steps": 0}, ValueError, "max_episode_steps"),
        ({"dt_s": -1.0}, ValueError, "dt_s"),
    ],
)
def test_invalid_arguments(kwargs: dict, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        TrackingVectorEnv(**{"num_envs": 2, **kwargs})


def test_bad_actions_seeds_and_options_raise_and_change_nothing() -> None:
    venv = TrackingVectorEnv(2)
    venv.reset(seed=0)
    before = venv.get_attr("state")
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.array([[0.1, 0.2], [np.nan, 0.0]]))
    assert all(np.array_equal(a, b) for a, b in zip(before, venv.get_attr("state"), strict=True))
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 2)))
    with pytest.raises(TypeError, match="dtype"):
        venv.step(np.array([["a", "b"], ["c", "d"]]))
    with pytest.raises(ValueError, match="seed"):
        venv.reset(seed=-1)
    with pytest.raises(ValueError, match="entries"):
        venv.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="unknown reset options"):
        venv.reset(options={"bogus": 1})
    with pytest.raises(TypeError, match="reset_mask"):
        venv.reset(options={"reset_mask": [True, False]})


def test_pinned_state_and_list_actions() -> None:
    venv = TrackingVectorEnv(2, trajectory="paper_line", init="paper")
    venv.reset(seed=0, options={"state": [0.5, 0.25, 0.1, 0.3, 0.0, 0.0]})
    for s in venv.get_attr("state"):
        np.testing.assert_array_equal(s, [0.5, 0.25, 0.1, 0.3, 0.0, 0.0])
    obs, *_ = venv.step([[0.1, 0.0], [1, -1]])
    assert obs.shape == (2, 17)


def test_sub_env_access_and_rendering() -> None:
    pytest.importorskip("PIL")
    venv = TrackingVectorEnv(2, render_mode="rgb_array")
    venv.reset(seed=0)
    for _ in range(3):
        venv.step(np.zeros((2, 2)))
    assert venv.get_attr("elapsed_steps") == (3, 3)
    refs = venv.call("reference", 1.0)
    assert len(refs) == 2 and refs[0].shape == (8,)
    venv.set_attr("note", ["a", "b"])
    assert venv.get_attr("note") == ("a", "b")
    frames = venv.render()
    assert frames is not None and len(frames) == 2 and frames[0].shape == (480, 480, 3)


def test_batched_baseline_evaluation() -> None:
    params = json.loads(_paper_case2_json())
    venv = TrackingVectorEnv(5, trajectory="random", disturbance="random", horizon_s=3.0, num_threads=2)
    stats = venv.evaluate_baseline(params, episodes_per_env=2, seed=30, record=True)
    assert set(stats) == {*EVAL_NAMES, *RECORD_NAMES}
    assert all(stats[k].shape == (5, 2) for k in EVAL_NAMES)
    length = stats["length_steps"]
    assert length.dtype == np.int64 and np.all((1 <= length) & (length <= venv.max_episode_steps))
    k = venv.max_episode_steps
    err = stats["pos_error"]
    assert err.shape == (5, 2, k + 1) and stats["tau_u"].shape == (5, 2, k)
    for i in range(5):
        for e in range(2):
            assert np.all(np.isfinite(err[i, e, : length[i, e] + 1])) and np.all(np.isnan(err[i, e, length[i, e] + 1:]))
    np.testing.assert_allclose(stats["rms_error_m"], np.sqrt(np.nanmean(err[..., 1:] ** 2, -1)), rtol=1e-12)
    # sub-env 3 is what a batch of one seeded with 33 plays, on any number of threads
    one = TrackingVectorEnv(1, trajectory="random", disturbance="random", horizon_s=3.0, num_threads=1)
    solo = one.evaluate_baseline(params, episodes_per_env=2, seed=33)
    for name in EVAL_NAMES:
        assert stats[name][3].tobytes() == solo[name][0].tobytes(), name
    # NTSMC is the same law without the fast terms, and scores differently
    ntsmc = venv.evaluate_baseline({**params, "alpha1": 0.0, "alpha2": 0.0}, seed=30)
    assert not np.array_equal(ntsmc["return"], stats["return"][:, :1])
    with pytest.raises(ValueError, match="episodes_per_env"):
        venv.evaluate_baseline(params, episodes_per_env=0)
    # the range error names the argument's field, as its type errors do
    with pytest.raises(ValueError, match=r"^invalid params\.phi = -1: must be finite and in \(0, 1000\]$"):
        venv.evaluate_baseline({**params, "phi": -1.0})


def _paper_case2_json() -> str:
    """ControllerParams::PAPER_CASE2 (SPEC §6) as JSON."""
    return json.dumps({"g_x": 2.0, "g_y": 2.0, "h_x": 0.5, "h_y": 0.5, "alpha1": 1.0, "alpha2": 1.5, "beta1": 1.5,
                       "beta2": 2.0, "gamma1": 7 / 3, "gamma2": 5 / 3, "k1": 10.0, "k2": 10.0, "l1": 10.0,
                       "l2": 10.0, "phi": 0.01, "ue_int0": 0.05, "den_min": 0.01})
