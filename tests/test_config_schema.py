"""The configuration's one typed crossing into Rust (issue 13, item 3): the Python TypedDicts
match the Rust schema, errors name dotted paths, values cross bit-exactly, and the derived
values come from the kernel."""

from __future__ import annotations

import math
import struct
from typing import Any, TypedDict

import gymnasium as gym
import numpy as np
import pytest

import auv_gym
from auv_gym import _core
from auv_gym.config import (
    RewardDict,
    TaskConfig,
    build_config,
    check_config,
    default_config,
    merge_config,
    schema_diff,
    typed_fields,
)
from auv_gym.controllers import controller_params

VEC = "vector_entry_point"


# --- the TypedDicts and the Rust schema cannot drift ----------------------------------------


def test_the_typed_dicts_match_the_rust_schema() -> None:
    assert schema_diff() == []
    rust = _core.config_fields()
    # the comparison is over every level, the kinds' fields included
    assert {"", "trajectory.trajectory", "randomization.params.m_kg", "init"} <= set(rust)
    assert "num_legs" in rust["trajectory.trajectory"] and "kind" in rust["init"]
    assert typed_fields()["randomization.accel"] == set(rust["randomization.accel"])


def test_the_comparison_catches_a_drift_either_way() -> None:
    rust = {p: list(f) for p, f in _core.config_fields().items()}
    # a field the Rust side grew that no TypedDict has
    grown = {**rust, "reward": [*rust["reward"], "w_new"]}
    diff = schema_diff(rust=grown)
    assert diff == ["reward: only in Rust ['w_new'], only in the TypedDict []"], diff
    # a field the Rust side lost
    lost = {**rust, "init": [f for f in rust["init"] if f != "x_m"]}
    assert schema_diff(rust=lost) == ["init: only in Rust [], only in the TypedDict ['x_m']"]
    # a whole sub-dict the TypedDicts do not describe
    more = {**rust, "sensors": ["rate_hz"]}
    assert schema_diff(rust=more) == ["sensors: in the Rust schema (['rate_hz']) but no TypedDict describes it"]

    # and from the Python side: a TypedDict with a field the kernel does not take
    diff = schema_diff(typed=typed_fields(Task2))
    assert diff == ["reward: only in Rust [], only in the TypedDict ['w_extra']"], diff


class Reward2(RewardDict, total=False):
    w_extra: float


class Task2(TaskConfig, total=False):
    reward: Reward2  # type: ignore[misc]


class Leaf(TypedDict):
    a: int


class Root(TypedDict):
    x: Leaf | None
    y: float


def test_typed_fields_walk_unions_of_typed_dicts() -> None:
    assert typed_fields(Root) == {"": {"x", "y"}, "x": {"a"}}


# --- errors name the dotted path, the value and the range -------------------------------------


def _lawnmower(**fields: Any) -> dict[str, Any]:
    cfg = default_config()
    traj = {"kind": "lawnmower", "x0_m": 0.0, "y0_m": 0.0, "direction_rad": 0.0, "leg_length_m": 20.0,
            "spacing_m": 6.0, "speed_m_s": 0.75, "num_legs": 4, "turn_duration_s": 17.5, "first_turn_left": True}
    cfg["trajectory"] = {"source": "fixed", "trajectory": {**traj, **fields}}
    return cfg


def test_the_issue_examples_name_the_field_not_a_json_column() -> None:
    # {"kind": "lawnmower", "num_legs": 2**40}: inside two internally tagged enums
    for call in (lambda: build_config(trajectory={"kind": "lawnmower", "num_legs": 2**40}),
                 lambda: _core.Kernel(_lawnmower(num_legs=2**40), 1),
                 lambda: _core.check_config(_lawnmower(num_legs=2**40))):
        with pytest.raises(ValueError) as e:
            call()
        msg = str(e.value)
        assert msg == "invalid trajectory.trajectory.num_legs = 1099511627776: must be an integer in [0, 4294967295]"
    # a NaN gain of the Rust-side evaluation
    p = {**controller_params("nftsm", "paper"), "k1": math.nan}
    k = _core.Kernel(build_config(horizon_s=0.5), 2)
    with pytest.raises(ValueError, match=r"^invalid params\.k1 = nan: must be finite$"):
        k.rollout_baseline(p)
    v = gym.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode=VEC, horizon_s=0.5).unwrapped
    with pytest.raises(ValueError, match=r"^invalid params\.k1 = nan: must be finite$"):
        v.evaluate_baseline(p)
    with pytest.raises(TypeError, match=r"^nominal\.m_kg must be a real number, got \"heavy\"$"):
        v.evaluate_baseline(controller_params("nftsm", "paper"), nominal={**auv_gym.config.PARAMS_PRESETS["paper"],
                                                                           "m_kg": "heavy"})
    v.close()


@pytest.mark.parametrize(
    ("cfg", "exc", "message"),
    [
        (_lawnmower(num_legs=1.5), TypeError,
         "trajectory.trajectory.num_legs must be an integer in [0, 4294967295], got 1.5"),
        (_lawnmower(first_turn_left=1), TypeError, "trajectory.trajectory.first_turn_left must be a bool, got 1"),
        (_lawnmower(num_legs=0), ValueError,  # the kernel's range check
         "invalid trajectory.trajectory.num_legs = 0: must be finite and in [2, 1000000]"),
        (_lawnmower(spacing_m=math.inf), ValueError, "invalid trajectory.trajectory.spacing_m = inf: must be finite"),
        (_lawnmower(spacing_m=np.float32("nan")), ValueError,
         "invalid trajectory.trajectory.spacing_m = nan: must be finite"),
        ({**default_config(), "dt_s": True}, TypeError, "dt_s must be a real number, got true"),
        ({**default_config(), "substeps": 2.0}, TypeError, "substeps must be an integer in [0, 4294967295], got 2.0"),
        ({**default_config(), "substeps": 2**70}, ValueError,
         "invalid substeps = 1.180592e+21: must be an integer in [0, 4294967295]"),
        ({**default_config(), "dt_s": 10**400}, ValueError, "invalid dt_s = 1e+400: must be finite (it is too large"),
        ({**default_config(), "observation": 17}, TypeError, "observation must be a string, got 17"),
        ({**default_config(), "disturbance": {"kind": "uniform_constant", "d_u": [0.0, math.nan], "d_v": [0.0, 0.0],
                                             "d_r": [0.0, 0.0]}}, ValueError,
         "invalid disturbance.d_u[1] = nan: must be finite"),
        ({**default_config(), "disturbance": {"kind": "uniform_constant", "d_u": [0.0, 1.0, 2.0], "d_v": [0.0, 0.0],
                                             "d_r": [0.0, 0.0]}}, ValueError,
         "invalid disturbance.d_u = [0.0,1.0,2.0]: must be a list [lo, hi] of 2 real numbers"),
        ({**default_config(), "init": {"kind": "fixed", "x_m": 0.0}}, ValueError, "missing field `y_m` (in init)"),
        ({**default_config(), "init": {"kind": "teleport"}}, ValueError,
         "invalid init.kind: unknown variant `teleport`"),
        ({**default_config(), 3: 1.0}, TypeError, "the configuration: keys must be strings, got 3"),
        ({**default_config(), "reward": {**default_config()["reward"], "w_track": object()}}, TypeError,
         "reward.w_track must be a number, a string, a bool, a list or a dict, got object"),
    ],
)
def test_each_error_names_its_dotted_path(cfg: dict[str, Any], exc: type, message: str) -> None:
    with pytest.raises(exc) as e:
        _core.check_config(cfg)
    assert str(e.value).startswith(message), str(e.value)
    assert "column" not in str(e.value)


def test_a_json_text_is_refused_with_a_pointer_to_the_dict() -> None:
    with pytest.raises(TypeError, match=r"a dict \(auv_gym\.build_config\(\)"):
        _core.Kernel('{"dt_s": 0.05}', 1)


# --- values cross exactly; the normalised config and the derived values come back ------------


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def test_floats_ints_and_bools_cross_bit_exactly() -> None:
    rng = np.random.default_rng(7)
    for _ in range(50):
        # arbitrary doubles in range: many mantissa bits, subnormal-adjacent values, -0.0
        x0, y0 = (float(v) for v in rng.uniform(-1e3, 1e3, size=2))
        direction = float(rng.uniform(-3.0, 3.0))
        cfg = _lawnmower(x0_m=x0, y0_m=y0, direction_rad=direction, spacing_m=6.0 + 1e-13,
                         num_legs=int(rng.integers(2, 50)), first_turn_left=bool(rng.integers(2)))
        cfg["init"] = {"kind": "fixed", "x_m": x0 + 5e-324, "y_m": -0.0, "psi_rad": 0.1, "u_m_s": 1 / 3,
                       "v_m_s": 0.0, "r_rad_s": 2.0**-1074}
        out, _ = _core.check_config(cfg)
        t_in, t_out = cfg["trajectory"]["trajectory"], out["trajectory"]["trajectory"]
        for k, v in t_in.items():
            assert type(t_out[k]) is type(v), k
            if isinstance(v, float):
                assert _bits(t_out[k]) == _bits(v), k
            else:
                assert t_out[k] == v, k
        for k, v in cfg["init"].items():
            assert type(out["init"][k]) is type(v) and (k == "kind" or _bits(out["init"][k]) == _bits(v)), k


def test_numpy_scalars_and_arrays_read_as_python_numbers() -> None:
    cfg = default_config()
    cfg.update(dt_s=np.float64(0.1), horizon_s=np.float32(20.0), substeps=np.int64(3))
    cfg["disturbance"] = {"kind": "uniform_constant", "d_u": np.array([0.0, 0.5]), "d_v": (0.0, 0.1),
                          "d_r": [np.float32(0.0), 0.25]}
    out, _ = _core.check_config(cfg)
    assert type(out["substeps"]) is int and out["substeps"] == 3
    assert out["disturbance"]["d_u"] == [0.0, 0.5] and out["disturbance"]["d_v"] == [0.0, 0.1]
    assert type(out["horizon_s"]) is float and out["horizon_s"] == 20.0


def test_the_normalised_config_is_what_build_config_and_the_env_hold() -> None:
    merged = merge_config(trajectory="lawnmower", randomization="dr", task_version=1)
    cfg, derived = check_config(merged)
    assert cfg == build_config(trajectory="lawnmower", randomization="dr", task_version=1)
    env = auv_gym.TrackingEnv(trajectory="lawnmower", randomization="dr", task_version=1)
    assert env.config == cfg
    assert env.reward_bounds == derived["reward_bounds"]
    assert env.max_episode_steps == derived["max_steps"] == env._kernel.max_steps
    np.testing.assert_array_equal(env.observation_space.high, np.asarray(derived["obs_bounds"], dtype=np.float32))
    assert env._kernel.derived() == derived and env._kernel.config() == cfg


@pytest.mark.parametrize("dt", [0.05, 0.1, 0.04, 1 / 30, 0.4, 0.0125, 1.0])
def test_the_derived_values_are_the_formulas_the_python_side_used(dt: float) -> None:
    w = {"w_track": 0.7, "w_heading": 0.3, "w_effort": 0.01, "w_smooth": 0.2}
    cfg, d = check_config(merge_config(dt_s=dt, horizon_s=10.0, reward=w))
    assert d["render_fps"] == round(1.0 / dt) and type(d["render_fps"]) is int
    assert d["reward_bounds"] == (-(w["w_effort"] + w["w_smooth"]), w["w_track"] + w["w_heading"])
    assert d["max_steps"] == round(10.0 / dt) and d["dt_s"] == dt
    k = _core.Kernel(cfg, 1)
    assert d["obs_bounds"] == k.obs_bounds() and d["obs_dim"] == k.obs_dim == len(d["obs_bounds"])
    venv = gym.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode=VEC, dt_s=dt, horizon_s=10.0)
    assert venv.metadata["render_fps"] == round(1.0 / dt)
    venv.close()


def test_a_kernel_pickles_with_its_config_as_a_dict() -> None:
    import pickle

    k = _core.Kernel(build_config(trajectory="circle"), 2, "next_step")
    args = k.__getnewargs__()
    assert isinstance(args[0], dict) and args[0] == k.config()
    k2 = pickle.loads(pickle.dumps(k))
    assert k2.config() == k.config() and k2.derived() == k.derived()
