"""The NFTSM / NTSMC baseline policies (auv_gym.controllers): SB3 predict protocol, memory,
saturation reporting, agreement with the Rust closed loop, evaluate_policy on every id, and
tracking quality of the tuned gains."""

from __future__ import annotations

import copy
import json
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import auv_gym
from auv_gym import controllers
from auv_gym.controllers import NFTSM, NTSMC, SlidingModeController, controller_params, simulate

ROOT = Path(__file__).resolve().parents[1]
CLASSES = [NFTSM, NTSMC]
IDS = [c.__name__ for c in CLASSES]


def _obs_batch(n: int) -> np.ndarray:
    """Observations of the paper line at rest from a few start offsets."""
    env = gym.make("auv_gym/PaperLine-v0")
    obs, _ = env.reset(seed=0)
    rows = np.repeat(obs[None, :], n, axis=0)
    rows[:, 0] += np.linspace(-0.5, 0.5, n, dtype=np.float32)
    env.close()
    return rows


# --- SB3 protocol ---------------------------------------------------------------------------


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_predict_shapes_dtypes_and_range(cls: type[SlidingModeController]) -> None:
    env = gym.make("auv_gym/Tracking-v0")
    pol = cls(env)
    obs, _ = env.reset(seed=1)
    a, state = pol.predict(obs, episode_start=True)
    assert a.shape == (2,) and a.dtype == np.float32 and state is None
    assert env.action_space.contains(a)
    batch = np.stack([obs, obs * 0.5, obs])
    b, state = pol.predict(batch, episode_start=np.ones(3, dtype=bool))
    assert b.shape == (3, 2) and b.dtype == np.float32 and state is None
    assert pol.num_envs == 3
    assert np.all(np.abs(b) <= 1.0)
    # rows 0 and 2 are equal observations with fresh memories: equal actions
    assert np.array_equal(b[0], b[2])
    # float64 and list inputs are accepted
    c, _ = cls(env).predict(obs.astype(np.float64).tolist(), episode_start=[True])
    assert np.allclose(c, a)
    env.close()


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_episode_start_resets_the_memory_before_acting(cls: type[SlidingModeController]) -> None:
    # generous limits so the actions are unsaturated and reflect the memory
    kw = {"tau_u_max_n": 1e4, "tau_r_max_nm": 1e4, "dt_s": 0.05}
    obs = _obs_batch(3)
    pol = cls(**kw)
    first, _ = pol.predict(obs, episode_start=np.ones(3, dtype=bool))
    for _ in range(5):
        later, _ = pol.predict(obs, episode_start=np.zeros(3, dtype=bool))
    # the integral u~_e changed, so the same observation gives another surge command
    assert not np.allclose(later[:, 0], first[:, 0])
    again, _ = pol.predict(obs, episode_start=np.array([False, True, False]))
    assert np.array_equal(again[1], first[1])
    assert not np.allclose(again[[0, 2], 0], first[[0, 2], 0])
    # no episode_start: memory carries on; reset() starts over
    pol.reset()
    fresh, _ = pol.predict(obs)
    assert np.array_equal(fresh, first)
    pol.reset(np.array([True, False, False]))
    nxt, _ = pol.predict(obs)
    assert np.array_equal(nxt[0], first[0]) and not np.array_equal(nxt[1], first[1])


def test_a_new_batch_size_starts_fresh_memories() -> None:
    obs = _obs_batch(2)
    pol = NFTSM(tau_u_max_n=1e4, tau_r_max_nm=1e4)
    ref, _ = NFTSM(tau_u_max_n=1e4, tau_r_max_nm=1e4).predict(obs[:1])
    pol.predict(obs)
    pol.predict(obs)
    one, _ = pol.predict(obs[:1])
    assert pol.num_envs == 1 and np.array_equal(one, ref)


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_saturation_is_reported(cls: type[SlidingModeController]) -> None:
    obs = _obs_batch(4)
    tight = cls(tau_u_max_n=1.0, tau_r_max_nm=1.0)
    assert tight.saturated_fraction == 0.0
    a, _ = tight.predict(obs, episode_start=np.ones(4, dtype=bool))
    st = tight.stats
    assert st["steps"] == 4 and st["saturated_any"] == 4 and tight.saturated_fraction == 1.0
    assert np.all(np.abs(a) <= 1.0) and np.any(np.abs(a) == 1.0)
    loose = cls(tau_u_max_n=1e5, tau_r_max_nm=1e5)
    loose.predict(obs)
    assert loose.saturated_fraction == 0.0 and loose.stats["steps"] == 4
    tight.reset_stats()
    assert tight.stats == {"guard": 0, "saturated_any": 0, "saturated_r": 0, "saturated_u": 0, "steps": 0}


def test_limits_and_period_come_from_the_env_config() -> None:
    env = gym.make("auv_gym/Tracking-v0", tau_u_max_n=60.0, tau_r_max_nm=30.0, dt_s=0.1)
    pol = NFTSM(env)
    assert (pol.tau_u_max_n, pol.tau_r_max_nm, pol.dt_s) == (60.0, 30.0, 0.1)
    assert NFTSM.from_config(env.unwrapped.config).dt_s == 0.1
    assert NFTSM(env, dt_s=0.05).dt_s == 0.05
    default = auv_gym.default_config()
    plain = NTSMC()
    assert (plain.tau_u_max_n, plain.tau_r_max_nm, plain.dt_s) == (
        default["limits"]["tau_u_max_n"], default["limits"]["tau_r_max_nm"], default["dt_s"])
    env.close()


def test_determinism_pickle_and_deepcopy() -> None:
    obs = _obs_batch(3)
    a, b = NFTSM(), NFTSM()
    for _ in range(4):
        xa, _ = a.predict(obs)
        xb, _ = b.predict(obs)
        assert np.array_equal(xa, xb)
    for make_clone in (lambda p: pickle.loads(pickle.dumps(p)), copy.deepcopy):
        clone = make_clone(a)
        assert clone.stats == a.stats and clone.params == a.params
        for _ in range(3):
            ya, _ = a.predict(obs)
            yc, _ = clone.predict(obs)
            assert np.array_equal(ya, yc)


def test_bad_inputs_raise_clear_errors() -> None:
    pol = NFTSM()
    with pytest.raises(ValueError, match="shape"):
        pol.predict(np.zeros(16, dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        pol.predict(np.zeros((2, 3, 17), dtype=np.float32))
    bad = _obs_batch(2)
    bad[1, 4] = np.nan
    with pytest.raises(ValueError, match=r"observation\[4\] \(u_m_s\) of env 1"):
        pol.predict(bad)
    with pytest.raises(TypeError, match="dict observations"):
        pol.predict({"obs": np.zeros(17)})
    with pytest.raises(TypeError, match="real numbers"):
        pol.predict(np.array(["a"] * 17))
    with pytest.raises(ValueError, match="episode_start has 3 entries, expected 2"):
        pol.predict(_obs_batch(2), episode_start=np.ones(3, dtype=bool))
    with pytest.raises(ValueError, match="invalid gains = 'fast'"):
        NFTSM(gains="fast")
    with pytest.raises(ValueError, match="unknown controller parameters"):
        NFTSM(gains={"kappa": 1.0})
    with pytest.raises(ValueError, match=r"controller\.k1"):
        NFTSM(gains={"k1": -1.0})
    with pytest.raises(ValueError, match=r"controller\.gamma2"):
        NTSMC(gains={"gamma2": 2.5})
    with pytest.raises(TypeError, match="gains\\['phi'\\] must be a real number"):
        NFTSM(gains={"phi": "0.1"})
    with pytest.raises(ValueError, match="dt_s"):
        NFTSM(dt_s=0.0)
    with pytest.raises(ValueError, match=r"limits\.tau_u_max_n"):
        NFTSM(tau_u_max_n=-1.0)
    with pytest.raises(TypeError, match="auv_gym env"):
        NFTSM(object())
    with pytest.raises(TypeError, match="NFTSM or NTSMC"):
        SlidingModeController()


# --- gains ----------------------------------------------------------------------------------


def test_gain_sets() -> None:
    c1 = controller_params("nftsm", "paper")
    assert c1 == controller_params("nftsm", "paper_case1")
    assert (c1["alpha1"], c1["alpha2"], c1["beta1"], c1["beta2"], c1["k1"], c1["phi"]) == (1, 1, 1.3, 1.3, 10, 0.01)
    c2 = controller_params("nftsm", "paper_case2")
    assert (c2["alpha2"], c2["beta1"], c2["beta2"]) == (1.5, 1.5, 2.0)
    n2 = controller_params("ntsmc", "paper_case2")
    assert (n2["alpha1"], n2["alpha2"]) == (0.0, 0.0)
    assert {k: v for k, v in n2.items() if not k.startswith("alpha")} == {
        k: v for k, v in c2.items() if not k.startswith("alpha")}
    custom = NTSMC(gains={"phi": 0.2}).params
    assert custom == {**controller_params("ntsmc", "paper_case1"), "phi": 0.2}
    assert set(custom) == set(controllers.PARAM_FIELDS)
    # the tuned NTSMC is an NTSMC (SPEC §5); the package copy equals the tuning output
    assert controller_params("ntsmc")["alpha1"] == 0.0 == controller_params("ntsmc")["alpha2"]
    shipped = controllers.tuned_gains()
    full = json.loads((ROOT / "baselines" / "results" / "tuned_gains.json").read_text())
    assert shipped["version"] == full["version"] == controllers.TUNED_VERSION == max(controllers.TUNED_VERSIONS)
    for kind in ("nftsm", "ntsmc"):
        assert shipped[kind]["params"] == full[kind]["params"] == controller_params(kind, "tuned")
        assert controller_params(kind, f"tuned_v{controllers.TUNED_VERSION}") == controller_params(kind, "tuned")
        assert shipped[kind]["validation"] == full[kind]["validation"]
    # every older version stays available under its name, equal to its own tuning output
    for v in controllers.TUNED_VERSIONS[:-1]:
        old = controllers.tuned_gains(v)
        old_full = json.loads((ROOT / "baselines" / "results" / f"tuned_gains_v{v}.json").read_text())
        for kind in ("nftsm", "ntsmc"):
            assert old[kind]["params"] == old_full[kind]["params"] == controller_params(kind, f"tuned_v{v}")
            assert controller_params(kind, f"tuned_v{v}") != controller_params(kind, "tuned")
    # version 1 is what auv-gym 0.1.0 shipped as "tuned"
    v1 = controller_params("nftsm", "tuned_v1")
    assert (v1["k2"], v1["phi"]) == (100.0, 3.0)
    with pytest.raises(ValueError, match="tuned_v9"):
        controller_params("nftsm", "tuned_v9")
    with pytest.raises(ValueError, match="version = 9"):
        controllers.tuned_gains(9)
    assert shipped["setting"]["dt_s"] == auv_gym.default_config()["dt_s"]
    assert shipped["setting"]["limits"] == auv_gym.default_config()["limits"]
    assert shipped["train_seeds"][1] <= 10_000 and shipped["validation_seeds"][1] <= 10_000


# --- agreement with the Rust closed loop ------------------------------------------------------


@pytest.mark.parametrize(("gains", "steps", "tol_m"), [("tuned", 400, 1e-5), ("paper_case1", 40, 1e-5)])
def test_acting_from_observations_matches_the_closed_loop_at_the_env_period(gains: str, steps: int,
                                                                            tol_m: float) -> None:
    """The env (RK4 over dt_s, action from the float32 observation, zero-order hold) driven by
    the predictor equals `simulate` at dt = dt_s with the env's limits, up to the float32
    rounding of the observation. Measured largest position difference: 8e-7 m over the whole
    20 s with the tuned gains; 1.1e-6 m over the first 2 s with the paper's gains, which switch
    between the limits nearly every step (bang-bang), so from ~3 s on the rounding is amplified
    to a few mm and only the first 2 s are compared."""
    env = gym.make("auv_gym/PaperLine-v0")
    raw = env.unwrapped
    pol = NFTSM(env, gains=gains)
    obs, _ = env.reset(seed=0)
    states = [raw.state.copy()]
    start = True
    for _ in range(steps):
        a, _ = pol.predict(obs, episode_start=start)
        start = False
        obs, _, term, trunc, _ = env.step(a)
        assert not term
        states.append(raw.state.copy())
    lim = raw.config["limits"]
    tr = simulate("nftsm", gains, "paper_line", dt_s=raw.dt_s, horizon_s=steps * raw.dt_s,
                  limits=(lim["tau_u_max_n"], lim["tau_r_max_nm"]))
    s = np.array(states)
    assert len(tr["t"]) == len(s)
    dev = max(np.abs(s[:, 0] - tr["x"]).max(), np.abs(s[:, 1] - tr["y"]).max())
    assert dev < tol_m, dev
    env.close()


# --- SB3 evaluate_policy on every registered id -------------------------------------------------


@pytest.mark.parametrize("env_id", auv_gym.ENV_IDS)
@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_evaluate_policy_on_every_id(env_id: str, cls: type[SlidingModeController]) -> None:
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    def make() -> gym.Env:
        return Monitor(gym.make(env_id, horizon_s=3.0))

    venv = DummyVecEnv([make, make])
    venv.seed(10_000)
    pol = cls(venv.envs[0])
    rewards, lengths = evaluate_policy(pol, venv, n_eval_episodes=4, return_episode_rewards=True)
    assert len(rewards) == 4 and all(n == 60 for n in lengths)
    lo, hi = venv.envs[0].unwrapped.reward_bounds
    assert all(60 * lo <= r <= 60 * hi for r in rewards)
    assert pol.num_envs == 2 and pol.stats["steps"] >= 4 * 60
    venv.close()


@pytest.mark.parametrize("env_id", auv_gym.ENV_IDS)
def test_evaluate_policy_on_the_native_vector_env(env_id: str) -> None:
    """Through the SB3 adapter of the native batch (auv_gym.wrappers.sb3)."""
    from stable_baselines3.common.evaluation import evaluate_policy

    from auv_gym.wrappers import sb3 as sb3_adapter

    # the adapter reports episodes itself (no VecMonitor) and the controller reads its config
    venv = sb3_adapter.make_sb3_vec_env(env_id, num_envs=3, seed=10_000, horizon_s=3.0)
    for cls in CLASSES:
        pol = cls(venv)
        rewards, lengths = evaluate_policy(pol, venv, n_eval_episodes=6, return_episode_rewards=True)
        assert len(rewards) == 6 and all(n == 60 for n in lengths)
        assert pol.num_envs == 3
    venv.close()


def test_constructors_accept_sb3_and_gymnasium_vector_envs() -> None:
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from auv_gym.wrappers.sb3 import make_sb3_vec_env

    kw = {"tau_u_max_n": 60.0, "tau_r_max_nm": 40.0, "dt_s": 0.1}
    single = NFTSM(auv_gym.TrackingEnv(**kw))
    dummy = DummyVecEnv([lambda: Monitor(gym.make("auv_gym/Tracking-v0", **kw)) for _ in range(2)])
    sync = gym.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode="sync", **kw)
    native = gym.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
    adapter = make_sb3_vec_env("auv_gym/Tracking-v0", num_envs=2, **kw)
    for venv in (dummy, VecNormalize(dummy), sync, native, adapter, VecNormalize(adapter)):
        for cls in CLASSES:
            pol = cls(venv)
            got = (pol.tau_u_max_n, pol.tau_r_max_nm, pol.dt_s)
            assert got == (single.tau_u_max_n, single.tau_r_max_nm, single.dt_s) == (60.0, 40.0, 0.1), type(venv)
    other = DummyVecEnv([lambda: gym.make("CartPole-v1")])
    with pytest.raises(TypeError, match="auv_gym env"):
        NFTSM(other)
    mixed = DummyVecEnv([lambda: gym.make("auv_gym/Tracking-v0"), lambda: gym.make("auv_gym/Tracking-v0", dt_s=0.1)])
    with pytest.raises(ValueError, match="dt_s"):
        NFTSM(mixed)


def test_on_vec_normalize_the_controller_acts_on_the_raw_observations() -> None:
    """evaluate_policy(controller, VecNormalize(...)) scores the same episodes as without the
    normalisation: the controller maps the normalised observation back to the raw one."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecNormalize

    from auv_gym.wrappers.sb3 import make_sb3_vec_env

    def run(normalize: bool) -> tuple[list[float], list[int]]:
        venv = make_sb3_vec_env("auv_gym/RandomTracking-v0", num_envs=2, seed=10_000, horizon_s=2.0)
        env = VecNormalize(venv, norm_obs=True, norm_reward=True) if normalize else venv
        out = evaluate_policy(NFTSM(env), env, n_eval_episodes=4, return_episode_rewards=True)
        return out  # type: ignore[return-value]

    assert run(True) == run(False)
    venv = VecNormalize(make_sb3_vec_env("auv_gym/Tracking-v0", num_envs=2, seed=0))
    pol = NFTSM(venv)
    obs = venv.reset()
    raw = venv.get_original_obs()
    assert not np.array_equal(obs, raw)
    assert np.array_equal(pol.predict(obs)[0], NFTSM(venv.venv).predict(raw)[0])
    pol.reset()
    assert np.array_equal(pol.predict(raw)[0], NFTSM(venv.venv).predict(raw)[0])
    with pytest.raises(ValueError, match="raw observations"):
        pol.predict(raw + 1.0)


def test_evaluate_policy_resets_memory_between_episodes() -> None:
    """Two consecutive episodes with the same seed give the same return only if the memory is
    reset at the episode start (evaluate_policy passes the done flags as episode_start)."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make("auv_gym/PaperLine-v0", horizon_s=3.0))
    pol = NFTSM(env, gains={"phi": 1.0, "k1": 0.5, "k2": 0.5, "l1": 0.5, "l2": 0.5})
    r1, _ = evaluate_policy(pol, env, n_eval_episodes=2, return_episode_rewards=True)
    assert r1[0] == r1[1]  # fixed start, fixed reference: identical episodes
    # without resets the second episode would start from the first one's integral u~_e
    pol.reset()
    obs, _ = env.reset()
    a_fresh, _ = pol.predict(obs)
    for _ in range(59):
        pol.predict(obs)
    a_stale, _ = pol.predict(obs)
    assert not np.array_equal(a_fresh, a_stale)


# --- tuned gains track the default task ---------------------------------------------------------


def _run_default_task(cls: type[SlidingModeController], gains: str) -> tuple[np.ndarray, SlidingModeController]:
    """Tracking-v0 (5 m circle, random start within 1 m and 45 deg), 8 episodes with evaluation
    seeds 10000+; returns the position errors (steps x envs) and the policy."""
    n = 8
    env = gym.make_vec("auv_gym/Tracking-v0", num_envs=n, vectorization_mode="sync")
    pol = cls(env.envs[0], gains=gains)
    obs, _ = env.reset(seed=10_000)
    start = np.ones(n, dtype=bool)
    errs = []
    for _ in range(env.envs[0].unwrapped.max_episode_steps):
        a, _ = pol.predict(obs, episode_start=start)
        start[:] = False
        obs, _, term, trunc, info = env.step(a)
        assert not term.any()
        errs.append(info["pos_error"])
    assert trunc.all()
    env.close()
    return np.array(errs), pol


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_tuned_gains_track_the_default_task(cls: type[SlidingModeController]) -> None:
    """Measured on these 8 episodes with the tuned presets v2: final error 1.4e-6 m (NFTSM) and
    5.1e-4 m (NTSMC), largest error from 10 s on 7.2e-5 m and 1.1e-3 m, saturated fraction 9.3 %
    and 10.7 % (the initial approach). Thresholds: 0.01 m final, 0.02 m from 10 s on, 25 %
    saturated."""
    err, pol = _run_default_task(cls, "tuned")
    assert err[-1].max() < 0.01, err[-1]
    assert err[200:].max() < 0.02
    assert pol.saturated_fraction < 0.25, pol.stats


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_paper_gains_chatter_at_the_benchmark_period(cls: type[SlidingModeController]) -> None:
    """The reason for tuned gains: at dt_s = 0.05 s the paper's boundary layer (phi = 0.01,
    k = 10) switches between the actuator limits. Measured: 94 % of the decisions saturated on
    the same 8 episodes (both controllers), final error 4-5e-3 m. Threshold: more than 50 %."""
    err, pol = _run_default_task(cls, "paper")
    assert pol.saturated_fraction > 0.5, pol.stats
    assert err[-1].max() < 0.05  # it still tracks, roughly


def test_tuned_objective_values_reproduce() -> None:
    """The committed tuning report stays true for the current env: re-scoring the tuned sets on
    the validation episodes gives the recorded objective (re-run the tuning if this fails after
    a change of the dynamics, task or defaults)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("tune_controllers", ROOT / "baselines" / "tune_controllers.py")
    if spec is None or spec.loader is None:
        raise AssertionError("cannot load baselines/tune_controllers.py")
    tc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tc)
    full = json.loads((ROOT / "baselines" / "results" / "tuned_gains.json").read_text())
    a, b = full["validation_seeds"]
    ev = tc.Evaluator(list(range(a, b)))
    for kind in ("nftsm", "ntsmc"):
        got = ev(kind, full[kind]["params"])
        want = full[kind]["validation"]
        assert got["terminated"] == want["terminated"]
        assert got["objective"] == pytest.approx(want["objective"], rel=1e-6), kind
        assert got["saturated_fraction"] == pytest.approx(want["saturated_fraction"], abs=1e-3), kind
