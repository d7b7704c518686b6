"""Runs policies on scenarios with the batched Rust kernel and scores them.

All episodes of a scenario run in one kernel batch (one Rust call per control step for all
episodes); episode ``j`` is exactly what ``gym.make(...)`` with the scenario's keyword arguments
gives after ``reset(seed=seeds[j])``. The built-in controllers (NFTSM, NTSMC with any gains)
run their whole closed loop in one Rust call instead (``Kernel.rollout_baseline``), which
records the same steps bit for bit; either way the metrics are computed here, from the record
(:class:`Rollout`), by :func:`~auv_gym.benchmark.metrics.episode_metrics`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from numpy.typing import NDArray

from auv_gym import _core
from auv_gym._layout import (
    DIVERGED,
    FLAG_NAMES,
    INFO_NAMES,
    LOST_TRACK,
    OBS_WIDTHS,
    POS_ERROR,
    TAU_R,
    TAU_U,
    TERMINATED,
    TRUNCATED,
)
from auv_gym.benchmark.metrics import EpisodeMetrics, aggregate, iqm, record_metrics, saturated_steps
from auv_gym.benchmark.policies import PolicySpec
from auv_gym.benchmark.suite import Scenario
from auv_gym.config import build_config

__all__ = [
    "Rollout", "ScenarioRun", "baseline_rollout", "kernel_seed", "rollout", "run_scenario", "scenario_config",
    "score_runs",
]

OBS_DIM = int(_core.OBS_DIM)
#: Metric names aggregated in the results, with their per-episode field.
REPORTED = (
    "rms_error_m", "max_error_m", "rms_error_settled_m", "max_error_settled_m", "iae_m_s", "itae_m_s2",
    "convergence_time_s", "final_error_m", "effort_u_n2s", "effort_r_n2m2s", "chattering_u_n",
    "chattering_r_nm", "saturated_fraction", "success", "score_error_m",
)


def kernel_seed(seed: int) -> int:
    """The kernel seed a single env draws after ``reset(seed=seed)`` (see TrackingEnv.reset)."""
    rng, _ = seeding.np_random(seed)
    return int(rng.integers(2**64, dtype=np.uint64))


@dataclass
class ScenarioRun:
    """The episodes of one policy on one scenario."""

    scenario: str
    policy: str
    seeds: list[int]
    dt_s: float
    metrics: list[EpisodeMetrics]
    #: RMS error over the full horizon, steps after an early termination charged at
    #: ``lost_track_m`` (what the normalised score compares) [m]
    score_error_m: NDArray[np.float64]
    #: per-episode error curves, NaN after the episode ended, shape (episodes, K + 1) [m]
    errors: NDArray[np.float64] = field(repr=False)
    #: path of the first episode: columns x, y, x_d, y_d [m]
    path: NDArray[np.float64] = field(repr=False)

    def summary(self) -> dict[str, Any]:
        vals: dict[str, list[float]] = {k: [] for k in REPORTED}
        for i, m in enumerate(self.metrics):
            d = m.to_dict()
            for k in REPORTED:
                vals[k].append(float(self.score_error_m[i]) if k == "score_error_m" else float(d[k]))
        out: dict[str, Any] = {}
        for k, v in vals.items():
            finite = [x for x in v if math.isfinite(x)]
            agg = aggregate(finite).to_dict() if finite else {"mean": math.inf, "n": 0}
            if k == "convergence_time_s":
                agg["converged_fraction"] = len(finite) / len(v)
            out[k] = agg
        return out


#: Most episodes per scenario (``episodes`` of :func:`run_scenario`, ``--episodes``): all of
#: a scenario's episodes run in one batch that records every step (about 25 bytes per episode
#: and step, 20 MB per 1000 episodes of 800 steps), and every episode's metrics are reported.
MAX_EPISODES = 10_000


def check_episodes(episodes: int | None) -> None:
    """Raises ``ValueError`` unless ``episodes`` is ``None`` or an int in ``[1, MAX_EPISODES]``."""
    if episodes is None:
        return
    if not isinstance(episodes, int) or isinstance(episodes, bool) or not 1 <= episodes <= MAX_EPISODES:
        raise ValueError(f"invalid episodes = {episodes!r}: must be an integer in [1, {MAX_EPISODES}] "
                         "(episodes per scenario; every step of each is recorded)")


@dataclass
class Rollout:
    """The per-step record of a batch of episodes, one row per seed (what
    :func:`~auv_gym.benchmark.metrics.episode_metrics` reads)."""

    seeds: list[int]
    dt_s: float
    #: steps of a full episode (the horizon)
    horizon_steps: int
    #: the task's ``lost_track_m`` [m]
    lost_track_m: float
    #: position errors ``e_0..e_K``, NaN after the episode ended, shape (episodes, K + 1) [m]
    errors: NDArray[np.float64] = field(repr=False)
    #: applied inputs ``tau_1..tau_K`` (zero after the end), shape (episodes, K) [N, N m]
    tau_u: NDArray[np.float64] = field(repr=False)
    tau_r: NDArray[np.float64] = field(repr=False)
    #: per step, whether either input was at its limit, shape (episodes, K)
    saturated: NDArray[np.bool_] = field(repr=False)
    #: steps each episode ran, and how it ended
    length: NDArray[np.int64] = field(repr=False)
    terminated: NDArray[np.bool_] = field(repr=False)
    diverged: NDArray[np.bool_] = field(repr=False)
    lost_track: NDArray[np.bool_] = field(repr=False)
    #: undiscounted return of each episode (the task's reward)
    returns: NDArray[np.float64] = field(repr=False)
    #: path of the first episode: columns x, y, x_d, y_d [m]
    path: NDArray[np.float64] = field(repr=False)

    def metrics(self, *, settle_s: float, eps_m: float, success_bound_m: float) -> list[EpisodeMetrics]:
        """:func:`~auv_gym.benchmark.metrics.episode_metrics` of every episode."""
        return record_metrics(self.errors, self.tau_u, self.tau_r, self.saturated, self.length, self.terminated,
                              self.diverged, self.lost_track, self.dt_s, settle_s=settle_s, eps_m=eps_m,
                              success_bound_m=success_bound_m, horizon_steps=self.horizon_steps)

    def score_error_m(self) -> NDArray[np.float64]:
        """RMS error over the full horizon, the steps after an early end charged at
        ``lost_track_m`` (what the normalised score compares) [m]."""
        big_k = self.horizon_steps
        out = np.zeros(len(self.seeds))
        for i in range(len(self.seeds)):
            ln = int(self.length[i])
            e2 = np.sum(self.errors[i, 1 : ln + 1] ** 2) + (big_k - ln) * self.lost_track_m**2
            out[i] = math.sqrt(e2 / big_k)
        return out


def rollout(cfg: dict[str, Any], seeds: list[int], built: Any, name: str, what: str = "") -> Rollout:
    """Runs the built policy ``built`` (its ``act(obs, episode_start)``) on one episode per seed
    of the task ``cfg`` (a validated configuration), all in one kernel batch: episode ``j`` is
    what a single env with ``cfg`` gives after ``reset(seed=seeds[j])``. ``name`` and ``what``
    (the scenario) name the policy in errors.

    A built-in controller (``built.baseline_params``: its gains, as the benchmark's ``nftsm``,
    ``ntsmc``, ... have) runs in Rust (:func:`baseline_rollout`, the same record bit for bit).

    Raises:
        ValueError: the policy takes observations of another size, or returned actions of the
            wrong shape or non-finite actions.
    """
    baseline = getattr(built, "baseline_params", None)
    if baseline is not None:
        return baseline_rollout(cfg, seeds, baseline)
    n = len(seeds)
    kernel = _core.Kernel(cfg, n, "disabled")
    obs = np.zeros((n, int(kernel.obs_dim)), dtype=np.float32)
    rew = np.zeros(n, dtype=np.float64)
    # flags and infos column by column: flags[k] and info[k] hold FLAG_NAMES[k] and INFO_NAMES[k]
    # (their rows by name: auv_gym._layout)
    flags = np.zeros((len(FLAG_NAMES), n), dtype=np.bool_)
    info = np.zeros((len(INFO_NAMES), n), dtype=np.float64)
    kernel.reset_all_cols([kernel_seed(s) for s in seeds], obs, rew, flags, info)
    big_k = int(kernel.max_steps)
    dt = float(cfg["dt_s"])
    err = np.full((n, big_k + 1), np.nan)
    err[:, 0] = info[POS_ERROR]
    tau_u = np.zeros((n, big_k))
    tau_r = np.zeros((n, big_k))
    ret = np.zeros(n)
    alive = np.ones(n, dtype=np.bool_)
    length = np.full(n, big_k)
    term = np.zeros(n, dtype=np.bool_)
    div = np.zeros(n, dtype=np.bool_)
    lost = np.zeros(n, dtype=np.bool_)
    episode_start = np.ones(n, dtype=np.bool_)

    def path_row(k: int) -> list[float]:
        s = kernel.state(0)
        r = kernel.reference(0, k * dt)
        return [s[0], s[1], r[0], r[1]]

    want = getattr(built, "obs_dim", None) or OBS_DIM
    if want not in OBS_WIDTHS or want > obs.shape[1]:
        raise ValueError(f"policy {name!r} takes {want}-dimensional observations; the benchmark provides "
                         f"the leading {', '.join(map(str, OBS_WIDTHS))} of its {obs.shape[1]} (the -v0, -v1/-v2 "
                         "and -v3 layouts)")
    path = [path_row(0)]
    for k in range(big_k):
        a = np.asarray(built.act(obs[:, :want].copy(), episode_start.copy()))
        if a.shape != (n, 2):
            raise ValueError(f"policy {name!r} returned actions of shape {a.shape}, expected {(n, 2)}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"policy {name!r} returned non-finite actions on scenario {what!r}")
        kernel.step_cols(np.ascontiguousarray(a, dtype=np.float32), obs, rew, flags, info)
        episode_start[:] = False
        live = alive.copy()
        err[live, k + 1] = info[POS_ERROR, live]
        tau_u[live, k] = info[TAU_U, live]
        tau_r[live, k] = info[TAU_R, live]
        ret[live] += rew[live]
        if alive[0]:
            path.append(path_row(k + 1))
        ended = live & (flags[TERMINATED] | flags[TRUNCATED])
        length[ended] = k + 1
        term[ended] = flags[TERMINATED, ended]
        div[ended] = flags[DIVERGED, ended]
        lost[ended] = flags[LOST_TRACK, ended]
        alive &= ~ended
        if not alive.any():
            break
    lim = cfg["limits"]
    return Rollout(seeds=list(seeds), dt_s=dt, horizon_steps=big_k, lost_track_m=float(cfg["lost_track_m"]),
                   errors=err, tau_u=tau_u, tau_r=tau_r,
                   saturated=saturated_steps(tau_u, tau_r, lim["tau_u_max_n"], lim["tau_r_max_nm"]), length=length,
                   terminated=term, diverged=div, lost_track=lost, returns=ret, path=np.array(path))


def baseline_rollout(cfg: dict[str, Any], seeds: list[int], params: dict[str, float],
                     nominal: dict[str, float] | None = None) -> Rollout:
    """:func:`rollout` of NFTSM or NTSMC (``params``: the ``ControllerParams`` gains, as
    :func:`auv_gym.controllers.controller_params` gives them; ``nominal``: the controller's
    model, default the paper's) with the whole closed loop in one Rust call
    (``Kernel.rollout_baseline``): the controller acts on the observation and its float32
    action steps the env, exactly as :meth:`auv_gym.controllers.SlidingModeController.predict` does in the
    Python loop, so the record is the same bit for bit (a test holds them equal)."""
    n = len(seeds)
    kernel = _core.Kernel(cfg, n, "disabled")
    rec, _ = kernel.rollout_baseline(params, nominal, 1, [kernel_seed(s) for s in seeds], True)
    big_k = int(kernel.max_steps)
    dt = float(cfg["dt_s"])
    tau_u = rec["tau_u"].reshape(n, big_k)
    tau_r = rec["tau_r"].reshape(n, big_k)
    length = rec["length"].reshape(n).astype(np.int64)
    xy = rec["path"]
    path = [[xy[k, 0], xy[k, 1], *kernel.reference(0, k * dt)[:2]] for k in range(int(length[0]) + 1)]
    lim = cfg["limits"]
    return Rollout(seeds=list(seeds), dt_s=dt, horizon_steps=big_k, lost_track_m=float(cfg["lost_track_m"]),
                   errors=rec["pos_error"].reshape(n, big_k + 1), tau_u=tau_u, tau_r=tau_r,
                   saturated=saturated_steps(tau_u, tau_r, lim["tau_u_max_n"], lim["tau_r_max_nm"]), length=length,
                   terminated=rec["terminated"].reshape(n), diverged=rec["diverged"].reshape(n),
                   lost_track=rec["lost_track"].reshape(n), returns=rec["return"].reshape(n), path=np.array(path))


def scenario_config(scenario: Scenario) -> dict[str, Any]:
    """The task configuration the benchmark runs ``scenario`` on: its keyword arguments with the
    integral observation, whose first 17 components are the base one and first 27 the extended
    one, so policies of every layout read the same kernel (the reward, which differs, is not
    scored)."""
    cfg = build_config(**scenario.env_kwargs)
    cfg["observation"] = "integral"
    return cfg


def run_scenario(scenario: Scenario, policy: PolicySpec, episodes: int | None = None) -> ScenarioRun:
    """Runs ``policy`` on every evaluation episode of ``scenario``.

    Raises:
        ValueError: ``episodes`` outside ``[1, MAX_EPISODES]``; the policy returned actions of
            the wrong shape or non-finite actions.
    """
    check_episodes(episodes)
    cfg = scenario_config(scenario)
    seeds = scenario.seeds(episodes)
    built = policy.build(cfg, scenario.seed_base, scenario.agent_inference)
    ro = rollout(cfg, seeds, built, policy.name, scenario.name)
    metrics = ro.metrics(settle_s=scenario.settle_s, eps_m=scenario.eps_m, success_bound_m=scenario.success_bound_m)
    return ScenarioRun(scenario=scenario.name, policy=policy.name, seeds=seeds, dt_s=ro.dt_s, metrics=metrics,
                       score_error_m=ro.score_error_m(), errors=ro.errors, path=ro.path)


def _ratio_scores(ref: NDArray[np.float64], pol: NDArray[np.float64]) -> float:
    return float(np.mean(ref) / max(float(np.mean(pol)), 1e-12))


def score_runs(
    runs: dict[tuple[str, str], ScenarioRun], reference: str, policies: list[str], scenarios: list[str],
    *, n_boot: int = 1000, seed: int = 0,
) -> dict[str, Any]:
    """Normalised scores: per scenario, ``mean score_error(reference) / mean score_error(policy)``
    over the same seeds (1.0 is the reference, higher is better); the suite score is the IQM of
    the per-scenario scores. 95% CIs by a paired, seed-stratified bootstrap (fixed seed)."""
    rng = np.random.default_rng(seed)
    boot_idx = {s: rng.integers(0, len(runs[(reference, s)].seeds), size=(n_boot, len(runs[(reference, s)].seeds)))
                for s in scenarios}
    out: dict[str, Any] = {}
    for p in policies:
        per: dict[str, Any] = {}
        boot = np.zeros((n_boot, len(scenarios)))
        for j, s in enumerate(scenarios):
            ref = runs[(reference, s)].score_error_m
            pol = runs[(p, s)].score_error_m
            idx = boot_idx[s]
            b = np.array([_ratio_scores(ref[ix], pol[ix]) for ix in idx])
            boot[:, j] = b
            per[s] = {"score": _ratio_scores(ref, pol), "ci_low": float(np.quantile(b, 0.025)),
                      "ci_high": float(np.quantile(b, 0.975))}
        scores = np.array([per[s]["score"] for s in scenarios])
        suite_boot = np.array([iqm(row) for row in boot])
        out[p] = {
            "suite_score": iqm(scores),
            "ci_low": float(np.quantile(suite_boot, 0.025)),
            "ci_high": float(np.quantile(suite_boot, 0.975)),
            "scenarios": per,
        }
    return out
