"""Every documented error case raises the documented exception with a useful message."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import auv_gym


@pytest.fixture
def env() -> auv_gym.TrackingEnv:
    e = auv_gym.TrackingEnv()
    e.reset(seed=0)
    return e


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"dt_s": 0.0}, "dt_s"),
        ({"dt_s": 2.0}, "dt_s"),
        ({"dt_s": float("nan")}, "dt_s"),
        ({"substeps": 0}, "substeps"),
        ({"substeps": 5000}, "substeps"),
        ({"horizon_s": -1.0}, "horizon_s"),
        ({"horizon_s": 0.01}, "horizon_s"),
        ({"tau_u_max_n": -5.0}, "limits.tau_u_max_n"),
        ({"tau_r_max_nm": float("inf")}, "tau_r_max_nm"),
        ({"lost_track_m": 0.0}, "lost_track_m"),
        ({"trajectory": {"kind": "circle", "radius_m": -1.0}}, "trajectory.radius_m"),
        ({"trajectory": {"kind": "circle", "radius_m": 1.0, "omega_rad_s": 50.0}}, "trajectory.omega_rad_s"),
        ({"trajectory": "spiral"}, "trajectory"),
        ({"disturbance": "hurricane"}, "disturbance"),
        ({"disturbance": {"kind": "uniform_constant", "d_u": [1.0, 0.0], "d_v": [0, 0], "d_r": [0, 0]}},
         "disturbance.d_u"),
        ({"params": {"xu_kg_s": 3.0}}, "params.xu_kg_s"),
        ({"params": {"yv_dot_kg": 100.0}}, "params.yv_dot_kg"),
        ({"reward": {"w_track": -1.0}}, "reward.w_track"),
        ({"init": {"kind": "random", "u_min_m_s": 2.0, "u_max_m_s": 1.0}}, "init.u_min_m_s"),
        ({"envelope": {"u_max_m_s": 0.0}}, "envelope.u_max_m_s"),
        ({"reward": {"w_bogus": 1.0}}, "w_bogus"),
    ],
)
def test_invalid_config_raises_value_error_naming_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        auv_gym.TrackingEnv(**kwargs)


def test_range_message_gives_value_and_range() -> None:
    with pytest.raises(ValueError, match=r"invalid dt_s = -0\.1: must be finite and in \(0, 1\]"):
        auv_gym.TrackingEnv(dt_s=-0.1)


@pytest.mark.parametrize(
    "kwargs",
    [{"dt_s": "0.05"}, {"substeps": 1.5}, {"substeps": True}, {"tau_u_max_n": None},
     {"reward": {"w_track": "1"}}, {"trajectory": 3}, {"bogus_kwarg": 1}],
)
def test_wrong_types_raise_type_error(kwargs: dict) -> None:
    with pytest.raises(TypeError):
        auv_gym.TrackingEnv(**kwargs)


def test_invalid_config_through_gymnasium_make() -> None:
    with pytest.raises(ValueError, match="dt_s"):
        gym.make("auv_gym/Tracking-v0", dt_s=-1.0)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises_and_changes_nothing(env: auv_gym.TrackingEnv, bad: float) -> None:
    before = env.state.copy()
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.1, bad], dtype=np.float32))
    np.testing.assert_array_equal(env.state, before)
    assert env.elapsed_steps == 0


@pytest.mark.parametrize("action", [np.zeros(3, np.float32), np.zeros((1, 2), np.float32), np.zeros(1), 0.5])
def test_wrong_action_shape_raises_value_error(env: auv_gym.TrackingEnv, action) -> None:
    with pytest.raises(ValueError, match="shape"):
        env.step(action)


@pytest.mark.parametrize("action", [np.array(["a", "b"]), np.array([1 + 2j, 0]), np.array([True, False]),
                                    [None, None]])
def test_wrong_action_dtype_raises_type_error(env: auv_gym.TrackingEnv, action) -> None:
    with pytest.raises(TypeError, match="dtype"):
        env.step(action)


def test_out_of_range_actions_are_clipped(env: auv_gym.TrackingEnv) -> None:
    _, _, _, _, info = env.step(np.array([5.0, -7.0]))
    assert info["tau_u"] == env.config["limits"]["tau_u_max_n"]
    assert info["tau_r"] == -env.config["limits"]["tau_r_max_nm"]


def test_list_and_float64_actions_are_accepted(env: auv_gym.TrackingEnv) -> None:
    env.step([0.1, 0.2])
    env.step(np.array([0.1, 0.2]))
    env.step(np.array([1, 0]))


def test_unknown_reset_option_raises(env: auv_gym.TrackingEnv) -> None:
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"statee": [0] * 6})


@pytest.mark.parametrize(
    ("state", "exc", "match"),
    [
        ([0, 0, 0, 0, 0], ValueError, "shape"),
        ([0, 0, 0, np.nan, 0, 0], ValueError, "finite"),
        ([0, 0, 0, 50.0, 0, 0], ValueError, "velocities"),
        ([100.0, 0, 0, 0, 0, 0], ValueError, "lost_track_m"),
        (["a"] * 6, TypeError, "real numbers"),
    ],
)
def test_bad_pinned_state(env: auv_gym.TrackingEnv, state, exc, match) -> None:
    before = env.state.copy()
    with pytest.raises(exc, match=match):
        env.reset(options={"state": state})
    np.testing.assert_array_equal(env.state, before)


def test_invalid_render_mode() -> None:
    with pytest.raises(ValueError, match="render_mode"):
        auv_gym.TrackingEnv(render_mode="ascii")


def test_blow_up_terminates_cleanly_with_flag() -> None:
    # An absurdly light vehicle with a long control period: the first full-thrust step leaves
    # the velocity envelope. The episode ends with info["diverged"], finite outputs, no panic.
    env = auv_gym.TrackingEnv(params={"m_kg": 0.01, "xu_dot_kg": 0.0, "yv_dot_kg": 0.0, "iz_kgm2": 0.001,
                                      "nr_dot_kgm2": 0.0}, dt_s=1.0, horizon_s=100.0)
    obs, _ = env.reset(seed=0)
    obs, rew, term, trunc, info = env.step(np.array([1.0, 1.0], dtype=np.float32))
    assert term and info["diverged"] and not info["lost_track"]
    assert np.all(np.isfinite(obs)) and np.isfinite(rew)
    assert env.observation_space.contains(obs)
    assert rew == env.reward_bounds[0]


def test_losing_track_terminates() -> None:
    env = auv_gym.TrackingEnv(trajectory="paper_circle", init="paper", lost_track_m=1.5)
    env.reset(seed=0)
    for _ in range(400):
        _, _, term, _, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        if term:
            break
    assert term and info["lost_track"] and not info["diverged"]
    assert info["pos_error"] > 1.5
