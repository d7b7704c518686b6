"""The Rust kernel against the independent NumPy implementation in reference_model.py."""

from __future__ import annotations

import math

import numpy as np
import reference_model as ref_model

import auv_gym

# Tolerance: both integrate the same ODE with the same RK4 in float64; differences come from
# the order of floating-point operations and libm, so they stay near machine precision and
# grow only slowly with the number of steps.
STATE_RTOL = 1e-9
STATE_ATOL = 1e-9


def _rollout_compare(env_kwargs: dict, steps: int, seed: int) -> float:
    env = auv_gym.TrackingEnv(**env_kwargs)
    cfg = env.config
    c = ref_model.coefficients(cfg["params"])
    lim = cfg["limits"]
    dist = cfg["disturbance"]
    d = (dist["d_u"], dist["d_v"], dist["d_r"]) if dist["kind"] == "constant" else (0.0, 0.0, 0.0)
    traj = cfg["trajectory"]["trajectory"]
    obs, _ = env.reset(seed=seed)
    s = env.state.copy()
    rng = np.random.default_rng(seed)
    a_prev = np.zeros(2)
    worst = 0.0
    for k in range(steps):
        a = rng.uniform(-1, 1, size=2).astype(np.float32)
        obs, rew, term, trunc, info = env.step(a)
        a64 = a.astype(np.float64)
        s = ref_model.rk4(s, (a64[0] * lim["tau_u_max_n"], a64[1] * lim["tau_r_max_nm"]), c, d,
                          cfg["dt_s"], cfg["substeps"])
        t = (k + 1) * cfg["dt_s"]
        r = ref_model.circle_ref(t, traj)
        got = env.state
        np.testing.assert_allclose(got, s, rtol=STATE_RTOL, atol=STATE_ATOL, err_msg=f"step {k}")
        worst = max(worst, float(np.max(np.abs(got - s))))
        exp_obs = ref_model.observation(s, r, a64)
        np.testing.assert_allclose(obs, exp_obs.astype(np.float32), rtol=1e-6, atol=1e-6)
        assert math.isclose(rew, ref_model.reward(cfg["reward"], s, r, a64, a_prev), rel_tol=1e-9, abs_tol=1e-9)
        assert math.isclose(info["tau_u"], a64[0] * lim["tau_u_max_n"], rel_tol=1e-12)
        assert math.isclose(info["t"], t, rel_tol=1e-12)
        a_prev = a64
        if term or trunc:
            break
    return worst


def test_dynamics_match_numpy_reference_over_random_steps() -> None:
    worst = _rollout_compare({"trajectory": "circle", "lost_track_m": 1000.0, "horizon_s": 1000.0}, 400, 1)
    assert worst < 1e-8


def test_with_disturbance_and_substeps() -> None:
    _rollout_compare({"trajectory": "paper_circle", "disturbance": "paper", "substeps": 3, "dt_s": 0.1,
                      "lost_track_m": 1000.0, "horizon_s": 1000.0}, 300, 2)


def test_with_prestero_parameters() -> None:
    _rollout_compare({"params": "prestero", "lost_track_m": 1000.0, "horizon_s": 1000.0}, 300, 3)
