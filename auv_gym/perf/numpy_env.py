"""Independent pure-Python and NumPy implementations of the default tracking task, the
baselines of ``auv-gym perf``.

Written from SPEC §1 and the :class:`~auv_gym.TrackingEnv` docstring, not from the Rust code:
the 3-DOF model with RK4 (zero-order hold), the fixed circle reference, the reward, the
17-component observation clipped to the observation bounds, envelope (blow-up) and lost-track
terminations, truncation at the horizon, and NEXT_STEP autoreset with the random initial
state. They reproduce the kernel to rounding (``tests/test_perf.py``) except for the random
draws of the initial states (NumPy's generator instead of ChaCha8). They are written the way
one would write such an env in Python: clear, vectorised over envs with NumPy where batched,
with no attempt at micro-optimisation beyond that.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_gym.config import default_config

__all__ = ["NumpyTrackingVectorEnv", "PyTrackingEnv"]


class _Task:
    """The constants of a configuration (default: ``auv_gym/Tracking-v0``; circle only)."""

    def __init__(self, config: dict[str, Any] | None = None) -> None:
        cfg = default_config() if config is None else config
        traj = cfg["trajectory"]["trajectory"]
        if cfg["trajectory"]["source"] != "fixed" or traj["kind"] != "circle":
            raise ValueError("the NumPy reference implements the fixed circle reference only")
        p = cfg["params"]
        m, iz = p["m_kg"], p["iz_kgm2"]
        self.M1 = 1.0 / (m - p["xu_dot_kg"])
        self.M2 = 1.0 / (m - p["yv_dot_kg"])
        self.M3 = 1.0 / (iz - p["nr_dot_kgm2"])
        self.a23 = m - p["yv_dot_kg"]
        self.a13 = p["xu_dot_kg"] - m
        self.a12 = p["yv_dot_kg"] - p["xu_dot_kg"]
        self.Xu, self.Yv, self.Nr = p["xu_kg_s"], p["yv_kg_s"], p["nr_kgm2_s"]
        self.tau_u_max = cfg["limits"]["tau_u_max_n"]
        self.tau_r_max = cfg["limits"]["tau_r_max_nm"]
        self.dt = cfg["dt_s"]
        self.substeps = cfg["substeps"]
        self.max_steps = round(cfg["horizon_s"] / self.dt)
        self.lost = cfg["lost_track_m"]
        env = cfg["envelope"]
        self.u_max, self.v_max, self.r_max = env["u_max_m_s"], env["v_max_m_s"], env["r_max_rad_s"]
        self.w = cfg["reward"]
        self.R, self.om, self.ph = traj["radius_m"], traj["omega_rad_s"], traj["phase_rad"]
        self.cx, self.cy = traj["cx_m"], traj["cy_m"]
        init = cfg["init"]
        if init["kind"] != "random":
            raise ValueError("the NumPy reference implements the random initial state only")
        self.init = init
        # observation bounds: 2 lost, velocities from the envelope, reference derivatives
        # from the circle, body-frame errors 2 sqrt(2) lost, actions 1 (TrackingEnv docstring)
        e = 2.0 * self.lost
        rw = abs(self.R * self.om)

        def pad(x: float) -> float:
            return x * (1 + 1e-6) + 1e-6

        self.bounds = np.array(
            [e, e, 1, 1, self.u_max, self.v_max, self.r_max, pad(rw), pad(rw), pad(rw * abs(self.om)),
             pad(rw * abs(self.om)), pad(rw * self.om**2), pad(rw * self.om**2), e * math.sqrt(2),
             e * math.sqrt(2), 1, 1])
        self.reward_lo = -(self.w["w_effort"] + self.w["w_smooth"])


class PyTrackingEnv:
    """One env in plain Python (``math`` module): ``reset(seed) -> (obs, info)``,
    ``step(action) -> (obs, reward, terminated, truncated, info)``."""

    def __init__(self, config: dict[str, Any] | None = None) -> None:
        self.k = _Task(config)
        self.rng = np.random.default_rng()
        self.s = [0.0] * 6
        self.prev = (0.0, 0.0)
        self.steps = 0

    def _ref(self, t: float) -> tuple[float, ...]:
        k = self.k
        th = k.om * t + k.ph
        c, s = math.cos(th), math.sin(th)
        R, w = k.R, k.om
        return (k.cx + R * c, k.cy + R * s, -R * w * s, R * w * c, -R * w * w * c, -R * w * w * s,
                R * w**3 * s, -R * w**3 * c)

    def _f(self, s: list[float], tu: float, tr: float) -> list[float]:
        k = self.k
        _, _, psi, u, v, r = s
        c, sn = math.cos(psi), math.sin(psi)
        return [u * c - v * sn, u * sn + v * c, r, k.M1 * (k.Xu * u + k.a23 * v * r + tu),
                k.M2 * (k.Yv * v + k.a13 * u * r), k.M3 * (k.Nr * r + k.a12 * u * v + tr)]

    def _obs(self, s: list[float], ref: tuple[float, ...], a: tuple[float, float]) -> NDArray[np.float32]:
        x, y, psi, u, v, r = s
        xe, ye = x - ref[0], y - ref[1]
        c, sn = math.cos(psi), math.sin(psi)
        vals = [xe, ye, c, sn, u, v, r, *ref[2:], c * xe + sn * ye, -sn * xe + c * ye, a[0], a[1]]
        b = self.k.bounds
        return np.array([min(max(x, -b[i]), b[i]) for i, x in enumerate(vals)], dtype=np.float32)

    def reset(self, seed: int | None = None) -> tuple[NDArray[np.float32], dict[str, Any]]:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        k, init = self.k, self.k.init
        ref = self._ref(0.0)
        rho = init["pos_offset_max_m"] * math.sqrt(self.rng.random())
        ang = 2 * math.pi * self.rng.random()
        h = init["heading_offset_max_rad"]
        psi = math.atan2(ref[3], ref[2]) + self.rng.uniform(-h, h)
        u = self.rng.uniform(init["u_min_m_s"], init["u_max_m_s"])
        self.s = [ref[0] + rho * math.cos(ang), ref[1] + rho * math.sin(ang), psi, u, 0.0, 0.0]
        self.prev = (0.0, 0.0)
        self.steps = 0
        xe, ye = self.s[0] - ref[0], self.s[1] - ref[1]
        info = {"tau_u": 0.0, "tau_r": 0.0, "x_e": xe, "y_e": ye, "pos_error": math.hypot(xe, ye), "t": 0.0,
                "diverged": False, "lost_track": False}
        del k
        return self._obs(self.s, ref, (0.0, 0.0)), info

    def step(self, action: Any) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        k = self.k
        au = min(max(float(action[0]), -1.0), 1.0)
        ar = min(max(float(action[1]), -1.0), 1.0)
        tu, tr = au * k.tau_u_max, ar * k.tau_r_max
        s0 = self.s
        s = list(s0)
        h = k.dt / k.substeps
        for _ in range(k.substeps):
            k1 = self._f(s, tu, tr)
            k2 = self._f([a + 0.5 * h * b for a, b in zip(s, k1, strict=True)], tu, tr)
            k3 = self._f([a + 0.5 * h * b for a, b in zip(s, k2, strict=True)], tu, tr)
            k4 = self._f([a + h * b for a, b in zip(s, k3, strict=True)], tu, tr)
            s = [a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4, strict=True)]
        self.steps += 1
        t = self.steps * k.dt
        div = not (all(math.isfinite(x) for x in s) and abs(s[3]) <= k.u_max and abs(s[4]) <= k.v_max
                   and abs(s[5]) <= k.r_max)
        if div:
            s, t_obs = s0, (self.steps - 1) * k.dt
        else:
            t_obs = t
        ref = self._ref(t_obs)
        xe, ye = s[0] - ref[0], s[1] - ref[1]
        e = math.hypot(xe, ye)
        lost = (not div) and e > k.lost
        if div:
            rew = k.reward_lo
        else:
            w = k.w
            c, sn = math.cos(s[2]), math.sin(s[2])
            gx, gy = s[3] * c - s[4] * sn, s[3] * sn + s[4] * c
            n = math.hypot(gx, gy) * math.hypot(ref[2], ref[3])
            cos_dchi = max(-1.0, min(1.0, (gx * ref[2] + gy * ref[3]) / n)) if n > 1e-12 else 0.0
            du, dr = au - self.prev[0], ar - self.prev[1]
            rew = (w["w_track"] * math.exp(-e / w["track_scale_m"]) + w["w_heading"] * 0.5 * (1 + cos_dchi)
                   - w["w_effort"] * 0.5 * (au * au + ar * ar) - w["w_smooth"] * (du * du + dr * dr) / 8)
        obs = self._obs(s, ref, (au, ar))
        self.s = s
        self.prev = (au, ar)
        info = {"tau_u": tu, "tau_r": tr, "x_e": xe, "y_e": ye, "pos_error": e, "t": t, "diverged": div,
                "lost_track": lost}
        return obs, rew, div or lost, self.steps >= k.max_steps, info


class NumpyTrackingVectorEnv:
    """``n`` envs vectorised with NumPy (NEXT_STEP autoreset, dict-of-arrays info):
    ``reset(seed) -> (obs, info)``, ``step(actions) -> (obs, rewards, terminated, truncated,
    info)``."""

    def __init__(self, num_envs: int, config: dict[str, Any] | None = None) -> None:
        self.k = _Task(config)
        self.n = num_envs
        self.rng = np.random.default_rng()
        self.s = np.zeros((6, num_envs))
        self.prev = np.zeros((2, num_envs))
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.pending = np.zeros(num_envs, dtype=np.bool_)

    def _ref(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        k = self.k
        th = k.om * t + k.ph
        c, s = np.cos(th), np.sin(th)
        R, w = k.R, k.om
        return np.stack([k.cx + R * c, k.cy + R * s, -R * w * s, R * w * c, -R * w * w * c, -R * w * w * s,
                         R * w**3 * s, -R * w**3 * c])

    def _f(self, s: NDArray[np.float64], tu: NDArray[np.float64], tr: NDArray[np.float64]) -> NDArray[np.float64]:
        k = self.k
        _, _, psi, u, v, r = s
        c, sn = np.cos(psi), np.sin(psi)
        return np.stack([u * c - v * sn, u * sn + v * c, r, k.M1 * (k.Xu * u + k.a23 * v * r + tu),
                         k.M2 * (k.Yv * v + k.a13 * u * r), k.M3 * (k.Nr * r + k.a12 * u * v + tr)])

    def _obs(self, s: NDArray[np.float64], ref: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float32]:
        x, y, psi, u, v, r = s
        xe, ye = x - ref[0], y - ref[1]
        c, sn = np.cos(psi), np.sin(psi)
        vals = np.stack([xe, ye, c, sn, u, v, r, *ref[2:], c * xe + sn * ye, -sn * xe + c * ye, a[0], a[1]], axis=1)
        b = self.k.bounds
        out: NDArray[np.float32] = np.clip(vals, -b, b).astype(np.float32)
        return out

    def _draw(self, mask: NDArray[np.bool_]) -> None:
        k, init = self.k, self.k.init
        m = int(mask.sum())
        ref = self._ref(np.zeros(m))
        rho = init["pos_offset_max_m"] * np.sqrt(self.rng.random(m))
        ang = 2 * np.pi * self.rng.random(m)
        h = init["heading_offset_max_rad"]
        psi = np.arctan2(ref[3], ref[2]) + self.rng.uniform(-h, h, m)
        u = self.rng.uniform(init["u_min_m_s"], init["u_max_m_s"], m)
        self.s[:, mask] = np.stack([ref[0] + rho * np.cos(ang), ref[1] + rho * np.sin(ang), psi, u,
                                    np.zeros(m), np.zeros(m)])
        self.prev[:, mask] = 0.0
        self.steps[mask] = 0
        self.pending[mask] = False
        del k

    def _reset_info(self, mask: NDArray[np.bool_], info: dict[str, Any], obs: NDArray[np.float32]) -> None:
        ref = self._ref(np.zeros(int(mask.sum())))
        s = self.s[:, mask]
        obs[mask] = self._obs(s, ref, np.zeros((2, s.shape[1])))
        xe, ye = s[0] - ref[0], s[1] - ref[1]
        for key, val in (("tau_u", 0.0), ("tau_r", 0.0), ("x_e", xe), ("y_e", ye), ("pos_error", np.hypot(xe, ye)),
                         ("t", 0.0), ("diverged", False), ("lost_track", False)):
            info[key][mask] = val

    def reset(self, seed: int | None = None) -> tuple[NDArray[np.float32], dict[str, Any]]:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        every = np.ones(self.n, dtype=np.bool_)
        self._draw(every)
        info = _empty_info(self.n)
        obs = np.zeros((self.n, 17), dtype=np.float32)
        self._reset_info(every, info, obs)
        return obs, info

    def step(self, actions: Any) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_],
                                          NDArray[np.bool_], dict[str, Any]]:
        k = self.k
        a = np.clip(np.asarray(actions, dtype=np.float64).T, -1.0, 1.0)
        tu, tr = a[0] * k.tau_u_max, a[1] * k.tau_r_max
        s0 = self.s
        s = s0.copy()
        h = k.dt / k.substeps
        for _ in range(k.substeps):
            k1 = self._f(s, tu, tr)
            k2 = self._f(s + 0.5 * h * k1, tu, tr)
            k3 = self._f(s + 0.5 * h * k2, tu, tr)
            k4 = self._f(s + h * k3, tu, tr)
            s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        steps = self.steps + 1
        t = steps * k.dt
        div = ~(np.all(np.isfinite(s), axis=0) & (np.abs(s[3]) <= k.u_max) & (np.abs(s[4]) <= k.v_max)
                & (np.abs(s[5]) <= k.r_max))
        s = np.where(div, s0, s)
        ref = self._ref(np.where(div, t - k.dt, t))
        xe, ye = s[0] - ref[0], s[1] - ref[1]
        e = np.hypot(xe, ye)
        lost = ~div & (e > k.lost)
        w = k.w
        c, sn = np.cos(s[2]), np.sin(s[2])
        gx, gy = s[3] * c - s[4] * sn, s[3] * sn + s[4] * c
        nrm = np.hypot(gx, gy) * np.hypot(ref[2], ref[3])
        with np.errstate(divide="ignore", invalid="ignore"):
            cos_dchi = np.where(nrm > 1e-12, np.clip((gx * ref[2] + gy * ref[3]) / nrm, -1.0, 1.0), 0.0)
        d = a - self.prev
        rew = (w["w_track"] * np.exp(-e / w["track_scale_m"]) + w["w_heading"] * 0.5 * (1 + cos_dchi)
               - w["w_effort"] * 0.5 * (a[0] ** 2 + a[1] ** 2) - w["w_smooth"] * (d[0] ** 2 + d[1] ** 2) / 8)
        rew = np.where(div, k.reward_lo, rew)
        obs = self._obs(s, ref, a)
        term, trunc = div | lost, steps >= k.max_steps
        info = {"tau_u": tu, "tau_r": tr, "x_e": xe, "y_e": ye, "pos_error": e, "t": t, "diverged": div,
                "lost_track": lost}
        self.s, self.prev, self.steps = s, a, steps
        # NEXT_STEP: the envs that ended at the previous step are reset now
        pend = self.pending.copy()
        if pend.any():
            self._draw(pend)
            rew[pend] = 0.0
            term[pend] = False
            trunc[pend] = False
            self._reset_info(pend, info, obs)
        self.pending = term | trunc
        masks = np.ones(self.n, dtype=np.bool_)
        return obs, rew, term, trunc, {**info, **{f"_{key}": masks for key in info}}


def _empty_info(n: int) -> dict[str, Any]:
    f = {key: np.zeros(n) for key in ("tau_u", "tau_r", "x_e", "y_e", "pos_error", "t")}
    b = {key: np.zeros(n, dtype=np.bool_) for key in ("diverged", "lost_track")}
    return {**f, **b}
