"""Evidence that the default control period, limits and horizon make the tasks feasible.

The numbers asserted here are quoted in docs/model.md ("Defaults and why").
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import auv_gym
from auv_gym.config import DISTURBANCE_PRESETS, TRAJECTORY_PRESETS


def _steady_inputs(traj: dict, d_u: float = 0.0, d_r: float = 0.0) -> tuple[float, float]:
    """Steady (tau_u, tau_r) on a line or circle from SPEC §1: the sway equation fixes the drift
    v = -a13 u r / Yv, and |(u, v)| equals the reference speed."""
    p = auv_gym.config.PARAMS_PRESETS["paper"]
    m, iz = p["m_kg"], p["iz_kgm2"]
    m1, m3 = 1 / (m - p["xu_dot_kg"]), 1 / (iz - p["nr_dot_kgm2"])
    a23, a13, a12 = m - p["yv_dot_kg"], p["xu_dot_kg"] - m, p["yv_dot_kg"] - p["xu_dot_kg"]
    if traj["kind"] == "line":
        speed, r = traj["speed_m_s"], 0.0
    else:
        speed, r = traj["radius_m"] * abs(traj["omega_rad_s"]), traj["omega_rad_s"]
    u = speed / math.sqrt(1 + (a13 * r / p["yv_kg_s"]) ** 2)
    v = -a13 * u * r / p["yv_kg_s"]
    tau_u = -p["xu_kg_s"] * u - a23 * v * r - d_u / m1
    tau_r = -p["nr_kgm2_s"] * r - a12 * u * v - d_r / m3
    return tau_u, tau_r


def test_paper_circle_needs_about_36_newtons() -> None:
    tau_u, tau_r = _steady_inputs(TRAJECTORY_PRESETS["paper_circle"])
    assert 36.0 < tau_u < 37.0 and abs(tau_r + 6.74) < 0.01


@pytest.mark.parametrize("name", ["paper_line", "paper_circle", "circle"])
@pytest.mark.parametrize("dist", ["none", "paper"])
def test_steady_demand_leaves_margin_under_default_limits(name: str, dist: str) -> None:
    d = DISTURBANCE_PRESETS[dist]
    tau_u, tau_r = _steady_inputs(TRAJECTORY_PRESETS[name], d.get("d_u", 0.0), d.get("d_r", 0.0))
    lim = auv_gym.default_config()["limits"]
    # at most half of each limit in steady state: the rest is for transients and feedback
    assert abs(tau_u) <= 0.5 * lim["tau_u_max_n"], tau_u
    assert abs(tau_r) <= 0.5 * lim["tau_r_max_nm"], tau_r


def test_worst_random_disturbance_leaves_margin() -> None:
    d = DISTURBANCE_PRESETS["random"]
    lim = auv_gym.default_config()["limits"]
    # fastest random reference (1.2 m/s) against the largest surge and yaw disturbances
    tau_u, tau_r = _steady_inputs({"kind": "line", "speed_m_s": 1.2}, -d["d_u"][1], d["d_r"][1])
    assert abs(tau_u) <= 0.5 * lim["tau_u_max_n"] and abs(tau_r) <= 0.5 * lim["tau_r_max_nm"]


def test_default_integration_is_converged() -> None:
    """One RK4 step per 0.05 s control period against 64 sub-steps, over a full default episode
    of random bang-bang actions (the most demanding inputs). The position difference must be
    negligible against the centimetre scale of tracking errors: below 1 mm (measured: 2e-5 m)."""
    rng = np.random.default_rng(0)
    actions = rng.choice([-1.0, 1.0], size=(600, 2)).astype(np.float32)
    states = []
    for substeps in (1, 64):
        env = auv_gym.TrackingEnv(substeps=substeps, lost_track_m=1000.0)
        env.reset(seed=0)
        traj = []
        for a in actions:
            env.step(a)
            traj.append(env.state)
        states.append(np.array(traj))
    err = np.abs(states[0] - states[1]).max()
    assert err < 1e-3, err


def test_default_period_resolves_the_fastest_open_loop_mode() -> None:
    p = auv_gym.config.PARAMS_PRESETS["paper"]
    taus = {
        "surge": (p["m_kg"] - p["xu_dot_kg"]) / -p["xu_kg_s"],
        "sway": (p["m_kg"] - p["yv_dot_kg"]) / -p["yv_kg_s"],
        "yaw": (p["iz_kgm2"] - p["nr_dot_kgm2"]) / -p["nr_kgm2_s"],
    }
    dt = auv_gym.default_config()["dt_s"]
    assert min(taus.values()) / dt >= 20  # sway: 1.0 s = 20 control periods
