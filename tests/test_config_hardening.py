"""Configuration hardening (issue 14, items 3, 8 and 9): partial dicts take their kind's own
defaults, every bad input is a ValueError/TypeError naming the field or the file, messages
print numbers readably, and scalars follow one rule (numbers.Real/Integral, bool excluded)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import auv_gym
from auv_gym.config import (
    DISTURBANCE_DEFAULTS,
    DISTURBANCE_PRESETS,
    INIT_PRESETS,
    TRAJECTORY_DEFAULTS,
    TRAJECTORY_PRESETS,
    build_config,
    fmt_num,
    parse_autoreset_mode,
)
from auv_gym.randomization import PRESETS as RZ_PRESETS
from auv_gym.randomization import load, loads

VEC = "vector_entry_point"


# --- item 3: partial dicts -------------------------------------------------------------------


def test_a_partial_constant_disturbance_takes_zeros_not_the_paper_preset() -> None:
    d = build_config(disturbance={"kind": "constant", "d_u": 0.3})["disturbance"]
    assert d == {"kind": "constant", "d_u": 0.3, "d_v": 0.0, "d_r": 0.0}
    assert DISTURBANCE_PRESETS["paper"]["d_r"] != 0.0  # what it used to take


def test_a_partial_uniform_constant_takes_zero_ranges_not_the_random_preset() -> None:
    d = build_config(disturbance={"kind": "uniform_constant", "d_u": [-0.2, 0.3]})["disturbance"]
    assert d == {"kind": "uniform_constant", "d_u": [-0.2, 0.3], "d_v": [0.0, 0.0], "d_r": [0.0, 0.0]}


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"disturbance": {"kind": "none", "d_u": 0.3}}, r"disturbance\.d_u"),
        ({"disturbance": {"kind": "constant", "d_u": 0.3, "tau_s": 1.0}}, r"disturbance\.tau_s"),
        ({"disturbance": {"kind": "uniform_constant", "d_w": [0, 1]}}, r"disturbance\.d_w"),
        ({"trajectory": {"kind": "line", "radius_m": 2.0}}, r"trajectory\.radius_m"),
        ({"trajectory": {"source": "fixed", "trajectory": {"kind": "circle", "x0_m": 1.0}}},
         r"trajectory\.trajectory\.x0_m"),
        ({"trajectory": {"source": "random", "kind": "line"}}, r"trajectory\.kind"),
        ({"init": {"kind": "fixed", "pos_offset_max_m": 1.0}}, r"init\.pos_offset_max_m"),
        ({"params": {"mass": 3.0}}, r"params\.mass"),
        ({"randomization": {"accel": {"kind": "none", "sigma_u": 0.1}}}, r"randomization\.accel\.sigma_u"),
        ({"randomization": {"current": {"kind": "none", "speed_m_s": 0.1}}}, r"randomization\.current\.speed_m_s"),
    ],
)
def test_a_field_the_kind_does_not_take_raises_naming_it(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        build_config(**kwargs)


@pytest.mark.parametrize("kind", sorted(TRAJECTORY_DEFAULTS))
def test_a_partial_trajectory_takes_its_kind_defaults(kind: str) -> None:
    field, value = next((f, v) for f, v in TRAJECTORY_DEFAULTS[kind].items() if isinstance(v, float) and v > 0)
    traj = build_config(trajectory={"kind": kind, field: value * 1.25})["trajectory"]["trajectory"]
    assert traj == {"kind": kind, **TRAJECTORY_DEFAULTS[kind], field: value * 1.25}


def test_a_partial_init_takes_its_kind_defaults() -> None:
    init = build_config(init={"kind": "fixed", "psi_rad": 0.5})["init"]
    assert init == {**INIT_PRESETS["paper"], "psi_rad": 0.5}
    init = build_config(init={"kind": "random", "u_max_m_s": 1.0})["init"]
    assert init == {**INIT_PRESETS["random"], "u_max_m_s": 1.0}


def test_the_defaults_of_every_kind_are_a_valid_config() -> None:
    for kind in DISTURBANCE_DEFAULTS:
        assert build_config(disturbance={"kind": kind})["disturbance"] == {"kind": kind, **DISTURBANCE_DEFAULTS[kind]}
    for kind in TRAJECTORY_DEFAULTS:
        traj = build_config(trajectory={"kind": kind})["trajectory"]["trajectory"]
        assert traj == {"kind": kind, **TRAJECTORY_DEFAULTS[kind]}


@pytest.mark.parametrize("env_id", sorted(auv_gym.PRESETS))
def test_registered_envs_are_the_same_with_their_presets_spelled_out(env_id: str) -> None:
    """The registered ids name presets; spelling each preset out in full gives the same
    configuration, so kind defaults never enter a registered env (results stay the same)."""
    kw = dict(auv_gym.PRESETS[env_id])
    spelled = dict(kw)
    for key, presets in (("disturbance", DISTURBANCE_PRESETS), ("init", INIT_PRESETS)):
        if isinstance(kw.get(key), str):
            spelled[key] = dict(presets[kw[key]])
    if isinstance(kw.get("trajectory"), str) and kw["trajectory"] != "random":
        spelled["trajectory"] = dict(TRAJECTORY_PRESETS[kw["trajectory"]])
    if isinstance(kw.get("randomization"), str):
        spelled["randomization"] = dict(RZ_PRESETS[kw["randomization"]])
    assert build_config(**spelled) == build_config(**kw)


# --- item 8: exception types -----------------------------------------------------------------


def test_a_float_overflow_is_a_value_error_naming_the_field() -> None:
    with pytest.raises(ValueError, match=r"invalid dt_s = 1e\+400: must be finite"):
        build_config(dt_s=10**400)
    with pytest.raises(ValueError, match=r"trajectory\.radius_m = 1e\+400"):
        build_config(trajectory={"kind": "circle", "radius_m": 10**400})


def test_a_fixed_source_without_a_trajectory_names_the_missing_field() -> None:
    with pytest.raises(ValueError, match=r"missing trajectory\.trajectory"):
        build_config(trajectory={"source": "fixed"})


def test_a_deeply_nested_spec_is_a_value_error_not_a_recursion_error() -> None:
    deep: dict = {}
    cur = deep
    for _ in range(100_000):
        cur["accel"] = {}
        cur = cur["accel"]
    with pytest.raises(ValueError, match="nests more than"):
        build_config(randomization=deep)
    with pytest.raises(ValueError, match="nests more than"):
        build_config(reward={"w_track": json.loads("[" * 20 + "1.0" + "]" * 20)})


def test_malformed_files_name_the_file_and_line(tmp_path: Path) -> None:
    bad_json = tmp_path / "rz.json"
    bad_json.write_text('{\n  "obs_noise": {"pos_std_m": 0.1,}\n}\n')
    with pytest.raises(ValueError, match=r"rz\.json.*line 2"):
        load(bad_json)
    bad_toml = tmp_path / "rz.toml"
    bad_toml.write_text('[obs_noise]\npos_std_m = \n')
    with pytest.raises(ValueError, match=r"rz\.toml.*line 2"):
        gym.make("auv_gym/Tracking-v0", randomization=str(bad_toml))
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ValueError, match=r"deep\.json"):
        load(deep)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ValueError, match=r"bin\.toml"):
        load(binary)
    with pytest.raises(ValueError, match="invalid JSON at line 1"):
        loads("{")


# --- item 9: messages and scalar types -------------------------------------------------------


def test_tiny_and_huge_numbers_print_readably() -> None:
    with pytest.raises(ValueError) as e:
        build_config(dt_s=1e-300)
    assert "1e-300" in str(e.value) and len(str(e.value)) < 300, str(e.value)
    with pytest.raises(ValueError) as e:
        build_config(trajectory={"kind": "circle", "radius_m": 1e300})
    assert "1e300" in str(e.value) and len(str(e.value)) < 300, str(e.value)
    assert fmt_num(10**400) == "1e+400" and fmt_num(1e-300) == "1e-300" and fmt_num(42) == "42"


def test_too_many_steps_says_so() -> None:
    with pytest.raises(ValueError, match=r"horizon_s.*1e12 control steps, more than the 2\^32 - 1") as e:
        build_config(dt_s=1e-7, horizon_s=1e5)
    assert "shorter" not in str(e.value) and "at least one control period" not in str(e.value)


def test_nftsm_on_a_nan_observation_names_the_observation() -> None:
    ctrl = auv_gym.NFTSM()
    obs = np.zeros(17, np.float32)
    obs[3] = np.nan
    with pytest.raises(ValueError, match=r"observation\[3\] \(sin_psi\)") as e:
        ctrl.predict(obs)
    assert "action" not in str(e.value)


@pytest.mark.parametrize(
    ("mode", "expected"),
    [("next_step", AutoresetMode.NEXT_STEP), ("NEXT_STEP", AutoresetMode.NEXT_STEP),
     ("NextStep", AutoresetMode.NEXT_STEP), ("same_step", AutoresetMode.SAME_STEP),
     ("sameStep", AutoresetMode.SAME_STEP), ("Disabled", AutoresetMode.DISABLED),
     ("same-step", AutoresetMode.SAME_STEP), (AutoresetMode.DISABLED, AutoresetMode.DISABLED)],
)
def test_autoreset_mode_accepts_the_enum_its_names_and_values_in_any_case(mode, expected: AutoresetMode) -> None:
    assert parse_autoreset_mode(mode) is expected
    v = gym.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode=VEC, autoreset_mode=mode)
    assert v.unwrapped.autoreset_mode is expected
    v.close()


@pytest.mark.parametrize("mode", ["next", "", 1, None])
def test_other_autoreset_modes_are_rejected(mode) -> None:
    with pytest.raises(ValueError, match="autoreset_mode"):
        parse_autoreset_mode(mode)


def test_numpy_scalars_are_accepted_and_equal_to_python_ones() -> None:
    ref = build_config(dt_s=0.05, substeps=2, horizon_s=10.0, tau_u_max_n=60, task_version=1,
                       randomization={"obs_noise": {"pos_std_m": 0.25}, "actuator": {"delay_steps": 2}},
                       trajectory={"kind": "lawnmower", "num_legs": 3}, disturbance={"kind": "constant", "d_u": 0.5})
    cfg = build_config(dt_s=np.float64(0.05), substeps=np.int64(2),
                       horizon_s=np.float32(10.0), tau_u_max_n=np.int32(60), task_version=np.int8(1),
                       randomization={"obs_noise": {"pos_std_m": np.float32(0.25)},
                                      "actuator": {"delay_steps": np.uint8(2)}},
                       trajectory={"kind": "lawnmower", "num_legs": np.int64(3)},
                       disturbance={"kind": "constant", "d_u": np.float16(0.5)})
    assert cfg == ref
    # a float32 is taken at its float32 value (what the user passed), not rounded to a decimal
    assert build_config(dt_s=np.float32(0.05))["dt_s"] == float(np.float32(0.05))
    assert build_config(disturbance={"kind": "uniform_constant", "d_u": np.array([0.0, 0.5])})["disturbance"]["d_u"] \
        == [0.0, 0.5]


@pytest.mark.parametrize(
    "kwargs",
    [{"dt_s": True}, {"substeps": np.float64(2.0)}, {"substeps": np.bool_(True)}, {"task_version": True},
     {"randomization": {"actuator": {"delay_steps": True}}}, {"trajectory": {"kind": "lawnmower", "num_legs": 3.0}},
     {"horizon_s": np.bool_(True)}, {"horizon_s": 1 + 0j}],
)
def test_bools_and_non_integers_are_type_errors(kwargs: dict) -> None:
    with pytest.raises(TypeError):
        build_config(**kwargs)


def test_seeds_follow_one_rule_in_the_single_and_the_vector_env() -> None:
    single = auv_gym.TrackingEnv()
    vec = gym.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode=VEC)
    for bad, exc in ((True, TypeError), (np.bool_(False), TypeError), (1.0, TypeError), ("3", TypeError),
                     (-1, ValueError), (np.int64(-2), ValueError)):
        with pytest.raises(exc):
            single.reset(seed=bad)
        with pytest.raises(exc):
            vec.reset(seed=bad)
    o_int, _ = single.reset(seed=3)
    o_np, _ = single.reset(seed=np.int64(3))
    np.testing.assert_array_equal(o_int, o_np)
    v_int, _ = vec.reset(seed=3)
    v_np, _ = vec.reset(seed=np.uint32(3))
    np.testing.assert_array_equal(v_int, v_np)
    np.testing.assert_array_equal(v_int[0], o_int)
    vec.close()


def test_the_validated_config_is_plain_json() -> None:
    cfg = build_config(dt_s=np.float32(0.1), substeps=np.int64(3))
    assert json.loads(json.dumps(cfg)) == cfg
    assert type(cfg["substeps"]) is int and type(cfg["dt_s"]) is float and math.isfinite(cfg["dt_s"])


@pytest.mark.parametrize(
    ("kwargs", "exc", "where"),
    [
        ({"envelope": {"u_max_m_s": [1.0, 2.0]}}, TypeError,
         r"^envelope\.u_max_m_s must be a real number, got \[1\.0,2\.0\]"),
        ({"reward": {"w_bogus": 1.0}}, ValueError, r"unknown field `w_bogus`.*\(in reward\.w_bogus\)"),
        ({"disturbance": {"kind": "constant", "d_u": [0.0, 1.0]}}, TypeError,
         r"^disturbance\.d_u must be a real number"),
        ({"randomization": {"accel": {"kind": "gauss_markov", "sigma_u": 0.1}}}, ValueError,
         r"missing field `sigma_v` \(in randomization\.accel\)"),
        ({"trajectory": {"kind": "lawnmower", "num_legs": 2**40}}, ValueError, r"trajectory\.trajectory\.num_legs"),
    ],
)
def test_kernel_parse_errors_name_the_field_not_a_json_column(kwargs: dict, exc: type, where: str) -> None:
    with pytest.raises(exc, match=where) as e:
        build_config(**kwargs)
    assert "column" not in str(e.value)


def test_the_sb3_adapter_checks_seeds_as_the_gymnasium_envs_do() -> None:
    from auv_gym.wrappers.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("auv_gym/Tracking-v0", num_envs=2)
    for bad, exc in ((True, TypeError), (1.5, TypeError), (-1, ValueError), ("0", TypeError)):
        with pytest.raises(exc, match="seed"):
            venv.seed(bad)
    assert list(venv.seed(np.int64(4))) == [4, 5]
    obs = venv.reset()
    ref, _ = auv_gym.TrackingEnv().reset(seed=5)
    np.testing.assert_array_equal(obs[1], ref)
    venv.close()


def test_evaluate_baseline_takes_numpy_episode_counts_and_rejects_huge_ones() -> None:
    from auv_gym.controllers import controller_params

    v = gym.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode=VEC, horizon_s=0.5).unwrapped
    p = controller_params("nftsm", "tuned")
    a = v.evaluate_baseline(p, episodes_per_env=np.int64(1), seed=0)
    b = v.evaluate_baseline(p, episodes_per_env=1, seed=0)
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    with pytest.raises(ValueError, match=r"episodes_per_env = 1e\+400"):
        v.evaluate_baseline(p, episodes_per_env=10**400)
    with pytest.raises(TypeError, match="episodes_per_env"):
        v.evaluate_baseline(p, episodes_per_env=True)
    v.close()


def test_a_malformed_training_config_names_the_file_and_line(tmp_path: Path) -> None:
    from auv_gym.train import load_config

    bad = tmp_path / "ppo.toml"
    bad.write_text('version = 1\nalgo = "ppo\n')
    with pytest.raises(ValueError, match=r"ppo\.toml: invalid TOML: .*line 2"):
        load_config(bad)


def test_messages_about_huge_or_deep_values_stay_short() -> None:
    deep: dict = {}
    cur = deep
    for _ in range(100_000):
        cur["a"] = {}
        cur = cur["a"]
    for kwargs, exc in (({"dt_s": deep}, TypeError), ({"trajectory": "x" * 100_000}, ValueError),
                        ({"disturbance": {"kind": deep}}, TypeError), ({"observation": "y" * 100_000}, ValueError)):
        with pytest.raises(exc) as e:
            build_config(**kwargs)
        assert len(str(e.value)) < 400, str(e.value)[:500]
