"""An independent, deliberately slow NumPy implementation of the auv-gym equations.

Written from SPEC §1 and the TrackingEnv docstring, not from the Rust code, for
cross-checks: dynamics (paper eqs. 1-6), RK4 with zero-order-hold inputs, the reward and the
observation.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def coefficients(p: dict[str, float]) -> dict[str, float]:
    m, iz = p["m_kg"], p["iz_kgm2"]
    return {
        "M1": 1.0 / (m - p["xu_dot_kg"]),
        "M2": 1.0 / (m - p["yv_dot_kg"]),
        "M3": 1.0 / (iz - p["nr_dot_kgm2"]),
        "a23": m - p["yv_dot_kg"],
        "a13": p["xu_dot_kg"] - m,
        "a12": p["yv_dot_kg"] - p["xu_dot_kg"],
        "Xu": p["xu_kg_s"],
        "Yv": p["yv_kg_s"],
        "Nr": p["nr_kgm2_s"],
    }


def f(state: np.ndarray, tau: tuple[float, float], c: dict[str, float], d: tuple[float, float, float]) -> np.ndarray:
    x, y, psi, u, v, r = state
    tau_u, tau_r = tau
    return np.array([
        u * np.cos(psi) - v * np.sin(psi),
        u * np.sin(psi) + v * np.cos(psi),
        r,
        c["M1"] * (c["Xu"] * u + c["a23"] * v * r + tau_u) + d[0],
        c["M2"] * (c["Yv"] * v + c["a13"] * u * r) + d[1],
        c["M3"] * (c["Nr"] * r + c["a12"] * u * v + tau_r) + d[2],
    ])


def rk4(state: np.ndarray, tau: tuple[float, float], c: dict[str, float], d: tuple[float, float, float],
        dt: float, substeps: int) -> np.ndarray:
    h = dt / substeps
    s = np.array(state, dtype=np.float64)
    for _ in range(substeps):
        k1 = f(s, tau, c, d)
        k2 = f(s + 0.5 * h * k1, tau, c, d)
        k3 = f(s + 0.5 * h * k2, tau, c, d)
        k4 = f(s + h * k3, tau, c, d)
        s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def reward(w: dict[str, float], state: np.ndarray, ref: np.ndarray, a: np.ndarray, a_prev: np.ndarray) -> float:
    x, y, psi, u, v, _ = state
    e = math.hypot(x - ref[0], y - ref[1])
    gx, gy = u * math.cos(psi) - v * math.sin(psi), u * math.sin(psi) + v * math.cos(psi)
    n = math.hypot(gx, gy) * math.hypot(ref[2], ref[3])
    cos_dchi = (gx * ref[2] + gy * ref[3]) / n if n > 1e-12 else 0.0
    return (w["w_track"] * math.exp(-e / w["track_scale_m"])
            + w["w_heading"] * 0.5 * (1 + max(-1.0, min(1.0, cos_dchi)))
            - w["w_effort"] * 0.5 * float(a @ a)
            - w["w_smooth"] * float((a - a_prev) @ (a - a_prev)) / 8)


def observation(state: np.ndarray, ref: np.ndarray, a_prev: np.ndarray) -> np.ndarray:
    x, y, psi, u, v, r = state
    xe, ye = x - ref[0], y - ref[1]
    c, s = math.cos(psi), math.sin(psi)
    return np.array([xe, ye, c, s, u, v, r, *ref[2:8], c * xe + s * ye, -s * xe + c * ye, *a_prev])


def circle_ref(t: float, traj: dict[str, Any]) -> np.ndarray:
    R, w, ph = traj["radius_m"], traj["omega_rad_s"], traj["phase_rad"]
    th = w * t + ph
    c, s = math.cos(th), math.sin(th)
    return np.array([traj["cx_m"] + R * c, traj["cy_m"] + R * s, -R * w * s, R * w * c,
                     -R * w * w * c, -R * w * w * s, R * w**3 * s, -R * w**3 * c])
