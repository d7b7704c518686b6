"""Per-episode tracking metrics and their aggregation over seeds: the one definition of the
episode metrics, which the benchmark (:mod:`auv_gym.benchmark`, as ``auv_gym.benchmark.metrics``),
the gain tuner and ``TrackingVectorEnv.evaluate_baseline`` compute (a leaf module: NumPy only).

Every metric is computed from the per-step record of one episode sampled at the control
period ``dt``: the position error ``e_k = |p_k - p_d(t_k)|`` at ``t_k = k dt`` for
``k = 0..K`` (``k = 0`` is the reset observation) and the applied inputs ``tau_k`` held over
``[t_{k-1}, t_k)`` for ``k = 1..K``. Integrals use the rectangle rule consistent with the
zero-order hold: ``∫ f dt ≈ Σ_{k=1..K} f_k dt``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Aggregate",
    "EpisodeMetrics",
    "aggregate",
    "bootstrap_ci",
    "convergence_time",
    "episode_metrics",
    "iqm",
    "record_metrics",
    "saturated_steps",
]


def convergence_time(t: ArrayLike, e: ArrayLike, eps: float) -> float:
    """The first ``t`` after which ``|e|`` stays below ``eps`` for the rest of the run
    (the paper's definition). ``t[0]`` if it always does, ``inf`` if the last sample is not below ``eps``."""
    t_arr = np.asarray(t, dtype=np.float64)
    bad = np.flatnonzero(~(np.abs(np.asarray(e, dtype=np.float64)) < eps))
    if bad.size == 0:
        return float(t_arr[0])
    last = int(bad[-1])
    if last == t_arr.size - 1:
        return math.inf
    return float(t_arr[last + 1])


@dataclass(frozen=True)
class EpisodeMetrics:
    """Metrics of one episode (SI units)."""

    rms_error_m: float
    max_error_m: float
    rms_error_settled_m: float
    max_error_settled_m: float
    iae_m_s: float
    itae_m_s2: float
    convergence_time_s: float
    final_error_m: float
    effort_u_n2s: float
    effort_r_n2m2s: float
    chattering_u_n: float
    chattering_r_nm: float
    saturated_fraction: float
    length_steps: int
    terminated: bool
    diverged: bool
    lost_track: bool
    success: bool

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def episode_metrics(
    e: ArrayLike,
    tau_u: ArrayLike,
    tau_r: ArrayLike,
    saturated: ArrayLike,
    dt: float,
    *,
    settle_s: float,
    eps_m: float,
    success_bound_m: float,
    horizon_steps: int,
    terminated: bool = False,
    diverged: bool = False,
    lost_track: bool = False,
) -> EpisodeMetrics:
    """Metrics of one episode.

    Args:
        e: position errors ``e_0..e_K`` [m] (``K + 1`` samples, ``e_0`` at reset).
        tau_u, tau_r: applied inputs ``tau_1..tau_K`` [N, N m].
        saturated: per step, whether any input was at its limit (``K`` samples).
        dt: control period [s].
        settle_s: the settling window; "settled" metrics use ``t >= settle_s``.
        eps_m: error band of the convergence time.
        success_bound_m: success needs ``max e <= success_bound_m`` after settling, the full
            horizon (no termination) and no divergence.
        horizon_steps: steps of a full episode; shorter episodes ended early.
    """
    err = np.asarray(e, dtype=np.float64)
    tu = np.asarray(tau_u, dtype=np.float64)
    tr = np.asarray(tau_r, dtype=np.float64)
    sat = np.asarray(saturated, dtype=bool)
    k = tu.size
    if err.size != k + 1 or tr.size != k or sat.size != k:
        raise ValueError(f"need K+1 errors and K inputs, got {err.size} errors, {tu.size}/{tr.size}/{sat.size} inputs")
    if k == 0:
        raise ValueError("an episode needs at least one step")
    t = np.arange(k + 1) * dt
    steps_err = err[1:]
    settled = err[t >= settle_s - 1e-9 * dt]
    if settled.size == 0:
        settled = err[-1:]
    full = k >= horizon_steps and not terminated
    max_settled = float(settled.max())
    return EpisodeMetrics(
        rms_error_m=float(np.sqrt(np.mean(steps_err**2))),
        max_error_m=float(err.max()),
        rms_error_settled_m=float(np.sqrt(np.mean(settled**2))),
        max_error_settled_m=max_settled,
        iae_m_s=float(np.sum(steps_err) * dt),
        itae_m_s2=float(np.sum(t[1:] * steps_err) * dt),
        convergence_time_s=convergence_time(t, err, eps_m),
        final_error_m=float(err[-1]),
        effort_u_n2s=float(np.sum(tu**2) * dt),
        effort_r_n2m2s=float(np.sum(tr**2) * dt),
        chattering_u_n=float(np.sum(np.abs(np.diff(tu)))),
        chattering_r_nm=float(np.sum(np.abs(np.diff(tr)))),
        saturated_fraction=float(np.mean(sat)),
        length_steps=int(k),
        terminated=bool(terminated),
        diverged=bool(diverged),
        lost_track=bool(lost_track),
        success=bool(full and not diverged and max_settled <= success_bound_m),
    )


def saturated_steps(tau_u: ArrayLike, tau_r: ArrayLike, tau_u_max_n: float, tau_r_max_nm: float) -> NDArray[np.bool_]:
    """Per step, whether either applied input was at its limit (``|tau| >= limit (1 - 1e-12)``),
    elementwise over arrays of any shape; the ``saturated`` argument of :func:`episode_metrics`.
    Zero inputs (a record's steps after the end) are not saturated."""
    tu = np.asarray(tau_u, dtype=np.float64)
    tr = np.asarray(tau_r, dtype=np.float64)
    out: NDArray[np.bool_] = (np.abs(tu) >= tau_u_max_n * (1 - 1e-12)) | (np.abs(tr) >= tau_r_max_nm * (1 - 1e-12))
    return out


def record_metrics(
    errors: NDArray[np.float64],
    tau_u: NDArray[np.float64],
    tau_r: NDArray[np.float64],
    saturated: NDArray[np.bool_],
    length: NDArray[np.integer[Any]],
    terminated: NDArray[np.bool_],
    diverged: NDArray[np.bool_],
    lost_track: NDArray[np.bool_],
    dt: float,
    *,
    settle_s: float,
    eps_m: float,
    success_bound_m: float,
    horizon_steps: int,
) -> list[EpisodeMetrics]:
    """:func:`episode_metrics` of every row of a per-step record of episodes (the benchmark
    runner's :class:`~auv_gym.benchmark.runner.Rollout`, or the Rust rollout of
    ``TrackingVectorEnv.evaluate_baseline``): row ``i`` ran ``length[i]`` steps, with errors
    ``errors[i, :length[i] + 1]`` and inputs ``tau_u[i, :length[i]]`` (shapes ``(m, K + 1)``
    and ``(m, K)``)."""
    out = []
    for i in range(len(length)):
        ln = int(length[i])
        out.append(episode_metrics(
            errors[i, : ln + 1], tau_u[i, :ln], tau_r[i, :ln], saturated[i, :ln], dt,
            settle_s=settle_s, eps_m=eps_m, success_bound_m=success_bound_m, horizon_steps=horizon_steps,
            terminated=bool(terminated[i]), diverged=bool(diverged[i]), lost_track=bool(lost_track[i]),
        ))
    return out


def iqm(x: ArrayLike) -> float:
    """Interquartile mean as rliable defines it (Agarwal et al., NeurIPS 2021;
    ``rliable.metrics.aggregate_iqm``): the 25% trimmed mean of the flattened values,
    ``scipy.stats.trim_mean(x, 0.25, axis=None)``. ``int(0.25 n)`` values are cut from each end
    (none for ``n < 4``) and the rest averaged; computed here the way SciPy does (the same
    partition, then the mean), so the result equals SciPy's bit for bit without depending on it.
    Infinite values sort to the top and are cut when among the highest quarter; ``nan`` for no
    values."""
    v = np.asarray(x, dtype=np.float64).ravel()
    n = v.size
    if n == 0:
        return math.nan
    lowercut = int(0.25 * n)
    uppercut = n - lowercut
    part = np.partition(v, (lowercut, uppercut - 1))
    return float(np.mean(part[lowercut:uppercut]))


def bootstrap_ci(
    x: ArrayLike, stat: Any = np.mean, *, n_boot: int = 2000, level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of ``stat`` over the samples ``x``, with a
    fixed seed so the interval is reproducible bit for bit."""
    v = np.asarray(x, dtype=np.float64).ravel()
    if v.size == 0:
        return (math.nan, math.nan)
    if v.size == 1 or np.all(v == v[0]):
        s = float(stat(v))
        return (s, s)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, v.size, size=(n_boot, v.size))
    if stat is np.mean:
        # one reduction over the rows: each row is summed by the same pairwise loop as a
        # 1-D mean, so the bits are those of the loop below (tests/test_metrics.py), at a
        # fraction of its cost (it was most of `auv-gym bench`'s time)
        stats = v[idx].mean(axis=1)
    else:
        stats = np.array([stat(v[i]) for i in idx])
    a = (1.0 - level) / 2
    return (float(np.quantile(stats, a)), float(np.quantile(stats, 1 - a)))


@dataclass(frozen=True)
class Aggregate:
    """Mean, median, IQM and the bootstrap 95% CI of the mean over episodes."""

    mean: float
    median: float
    iqm: float
    ci_low: float
    ci_high: float
    n: int

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def aggregate(x: ArrayLike, *, seed: int = 0) -> Aggregate:
    """Aggregates per-episode values of one metric."""
    v: NDArray[np.float64] = np.asarray(x, dtype=np.float64).ravel()
    lo, hi = bootstrap_ci(v, np.mean, seed=seed)
    return Aggregate(
        mean=float(np.mean(v)) if v.size else math.nan,
        median=float(np.median(v)) if v.size else math.nan,
        iqm=iqm(v),
        ci_low=lo,
        ci_high=hi,
        n=int(v.size),
    )
