"""Domain randomisation through the Python API: the ``randomization=`` keyword, the
``RandomTrackingDR-v0`` id, the context (info and observation), the schema's JSON/TOML round
trips, validation errors, determinism, and that the nominal controllers degrade gracefully."""

from __future__ import annotations

import math
import tomllib
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import auv_gym
from auv_gym import _core
from auv_gym.randomization import CONTEXT_NAMES, PRESETS, dumps_json, dumps_toml, load, loads, resolve
from auv_gym.wrappers.sb3 import make_sb3_vec_env
from tests.test_vector import SHORT, _compare_across_resets, _pair

DR = "auv_gym/RandomTrackingDR-v0"
WITH_INFO = {**PRESETS["dr"], "context": "info"}
WITH_OBS = {**PRESETS["dr"], "context": "observation"}


def _rollout(env: gym.Env, seed: int, steps: int) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rng = np.random.default_rng(0)
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out += [obs, np.array([r])]
        if term or trunc:
            out.append(env.reset()[0])
    return out


@pytest.mark.parametrize("rz", [None, WITH_INFO, WITH_OBS])
def test_env_checker_passes_without_warnings(rz: dict | None) -> None:
    env = gym.make(DR) if rz is None else gym.make(DR, randomization=rz)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_dr_id_randomises_the_plant_and_the_observation() -> None:
    nominal = gym.make("auv_gym/RandomTracking-v0")
    dr = gym.make(DR)
    a, b = _rollout(nominal, 3, 50), _rollout(dr, 3, 50)
    # same seed: the same reference and start (randomisation draws after them) ...
    assert np.allclose(a[0][7:13], b[0][7:13])
    # ... but noise on the first observation, and different dynamics afterwards
    assert not np.array_equal(a[0][:2], b[0][:2])
    assert not np.allclose(a[-1], b[-1])
    assert dr.unwrapped.config["randomization"]["actuator"]["delay_steps"] == 1


def test_same_seed_same_rollout_bit_for_bit() -> None:
    for rz in (PRESETS["dr"], WITH_OBS):
        x = _rollout(gym.make(DR, randomization=rz, **SHORT), 11, 80)
        y = _rollout(gym.make(DR, randomization=rz, **SHORT), 11, 80)
        assert len(x) == len(y)
        for p, q in zip(x, y, strict=True):
            assert p.tobytes() == q.tobytes()


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("rz", [WITH_INFO, WITH_OBS])
def test_native_vector_env_equals_sync_vector_env_with_context(rz: dict, mode: AutoresetMode) -> None:
    n = 4
    native, sync = _pair(DR, n, mode, randomization=rz, **SHORT)
    ended = _compare_across_resets(native, sync, n, [5, None], 30, 1.2, 1)
    assert ended > 5


def test_context_in_the_observation_is_the_episode_context() -> None:
    env = gym.make(DR, randomization=WITH_OBS)
    assert env.observation_space.shape == (auv_gym.envs.tracking.OBS_DIM + len(CONTEXT_NAMES),)
    obs, _ = env.reset(seed=2)
    ctx = env.unwrapped.context()
    assert np.array_equal(obs[17:], ctx.astype(np.float32))
    scales = dict(zip(CONTEXT_NAMES, ctx, strict=True))
    assert 0.9 <= scales["scale_m"] <= 1.1 and 0.8 <= scales["scale_yv"] <= 1.2
    assert scales["actuator_lag_tau_s"] == 0.1 and scales["actuator_delay_steps"] == 1
    # the total mean disturbance: the task's random constants (RandomTracking-v0's "random")
    assert abs(scales["d_u_mean"]) <= 0.5 and scales["d_u_mean"] == env.unwrapped.disturbance()["d_u"]
    for _ in range(20):
        obs, *_ = env.step(np.zeros(2, np.float32))
        assert np.array_equal(obs[17:], ctx.astype(np.float32))
    # the controllers take the 39-value observation and ignore the context
    ctrl = auv_gym.NFTSM()
    assert np.array_equal(ctrl.predict(obs)[0], auv_gym.NFTSM().predict(obs[:17])[0])


def test_context_in_the_info_single_vector_and_sb3() -> None:
    env = gym.make(DR, randomization=WITH_INFO)
    _, info = env.reset(seed=4)
    assert info["context"].shape == (22,)
    assert "context" in env.step(np.zeros(2, np.float32))[4]
    assert "context" not in gym.make(DR).reset(seed=4)[1]  # off by default
    v = gym.make_vec(DR, num_envs=3, vectorization_mode="vector_entry_point", randomization=WITH_INFO)
    _, infos = v.reset(seed=4)
    assert np.array_equal(infos["context"][0], info["context"])
    assert infos["context"].shape == (3, 22) and infos["_context"].all()
    s = make_sb3_vec_env(DR, num_envs=3, seed=4, randomization=WITH_INFO, horizon_s=0.2)
    s.reset()
    assert np.array_equal(s.reset_infos[0]["context"], info["context"])
    for _ in range(4):
        _, _, dones, infos = s.step(np.zeros((3, 2), np.float32))
        if dones.any():
            # the terminal info carries the ended episode's context, reset_infos the new one
            assert np.array_equal(infos[0]["context"], info["context"])
            assert not np.array_equal(s.reset_infos[0]["context"], info["context"])
            break
    else:
        pytest.fail("no episode ended")


@pytest.mark.parametrize(
    ("rz", "exc", "match"),
    [
        ({"obs_noise": {"pos_std_m": -0.1}}, ValueError, r"randomization\.obs_noise\.pos_std_m = -0\.1"),
        ({"current": {"kind": "constant", "speed_m_s": 7.0, "direction_rad": 0.0}}, ValueError,
         r"randomization\.current\.speed_m_s = 7.*\[0, 5\]"),
        ({"params": {"m_kg": {"kind": "uniform", "lo": 1.2, "hi": 0.8}}}, ValueError, r"randomization\.params\.m_kg"),
        ({"accel": {"kind": "sinusoidal", "amp_u": [0, 0.1], "amp_v": [0, 0], "amp_r": [0, 0],
                    "freq_hz": [1.0, 30.0]}}, ValueError, r"randomization\.accel\.freq_hz.*Nyquist"),
        ({"actuator": {"lag_tau_s": 0.1, "delay_steps": 1.0}}, TypeError, r"delay_steps must be an int"),
        ({"actuator": {"delay_steps": -1}}, ValueError, r"delay_steps = -1"),
        ({"context": 1}, TypeError, r"randomization\.context must be a string"),
        ({"context": "sideways"}, ValueError, r"sideways"),
        ({"obs_noise": {"pos_std_m": float("nan")}}, ValueError, r"obs_noise\.pos_std_m = nan"),
        ({"noise": {}}, ValueError, r"invalid randomization field\(s\) \['noise'\]"),
        ("wild", ValueError, r"expected one of \['dr', 'none'\]"),
        (3, TypeError, r"randomization must be"),
    ],
)
def test_invalid_randomization_is_rejected_naming_the_field(rz: object, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        gym.make("auv_gym/Tracking-v0", randomization=rz)


def test_time_varying_kinds_are_rejected_in_the_task_disturbance() -> None:
    with pytest.raises(ValueError, match=r"disturbance\.kind = '?gauss_markov'?.*randomization\.accel"):
        gym.make("auv_gym/Tracking-v0", disturbance={"kind": "gauss_markov", "sigma_u": 0.1, "sigma_v": 0.0,
                                                      "sigma_r": 0.0, "tau_s": 1.0})


def test_json_and_toml_round_trips(tmp_path: Path) -> None:
    cfg = resolve("dr")
    assert loads(dumps_json(cfg)) == cfg
    assert tomllib.loads(dumps_toml(cfg)) == cfg
    assert loads(dumps_toml(cfg), "toml") == cfg
    for suffix, text in ((".json", dumps_json(cfg)), (".toml", dumps_toml(cfg))):
        p = tmp_path / f"rz{suffix}"
        p.write_text(text)
        assert load(p) == cfg
        env = gym.make("auv_gym/RandomTracking-v0", randomization=str(p))
        assert env.unwrapped.config["randomization"] == gym.make(DR).unwrapped.config["randomization"]
    # the kernel's complete form (every default filled in) is itself a valid input
    full = gym.make(DR).unwrapped.config["randomization"]
    assert gym.make("auv_gym/Tracking-v0", randomization=full).unwrapped.config["randomization"] == full
    with pytest.raises(ValueError, match="no such file"):
        load(tmp_path / "missing.toml")


def test_toml_writes_the_kernels_complete_form_and_refuses_non_finite_numbers() -> None:
    full = gym.make(DR).unwrapped.config["randomization"]
    assert tomllib.loads(dumps_toml(full)) == full
    assert loads(dumps_toml(full), "toml") == resolve(full)
    with pytest.raises(ValueError, match=r"randomization\.current\.speed_m_s\[1\] = inf"):
        dumps_toml({"current": {"kind": "random", "speed_m_s": [0.0, math.inf]}})
    with pytest.raises(TypeError):
        dumps_toml({"context": None})


def test_the_rust_default_is_all_off() -> None:
    cfg = _core.default_config()["randomization"]
    assert cfg["context"] == "off" and cfg["accel"] == {"kind": "none"} and cfg["current"] == {"kind": "none"}
    assert gym.make("auv_gym/Tracking-v0").observation_space.shape == (17,)


def test_nominal_controllers_degrade_gracefully_under_the_dr_distribution() -> None:
    """NFTSM and NTSMC (nominal model, noisy observation, lagged and delayed actuators,
    mismatched plant) still track every training-distribution episode: no divergence, no lost
    track, and a settled error that stays small."""
    from auv_gym.benchmark import load_policy
    from auv_gym.benchmark.runner import run_scenario
    from auv_gym.benchmark.suite import Scenario

    kw = {**auv_gym.PRESETS[DR]}
    scen = Scenario(name="dr", split="test", env_kwargs=kw, episodes=16, seed_base=70_000)
    calm = Scenario(name="nominal", split="test", env_kwargs={**auv_gym.PRESETS["auv_gym/RandomTracking-v0"]},
                    episodes=16, seed_base=70_000)
    for name in ("nftsm", "ntsmc"):
        run = run_scenario(scen, load_policy(name))
        ref = run_scenario(calm, load_policy(name))
        assert not any(m.diverged or m.lost_track for m in run.metrics), name
        err = float(np.mean(run.score_error_m))
        assert err < 4 * float(np.mean(ref.score_error_m)) + 0.05, (name, err)
