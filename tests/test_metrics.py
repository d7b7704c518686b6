"""Benchmark metrics on hand-computed signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_gym.benchmark.metrics import aggregate, bootstrap_ci, convergence_time, episode_metrics, iqm


def _m(e, tu, tr, sat, dt=0.5, **kw):
    args = {"settle_s": 1.0, "eps_m": 0.15, "success_bound_m": 0.5, "horizon_steps": len(tu)}
    args.update(kw)
    return episode_metrics(e, tu, tr, sat, dt, **args)


def test_metrics_of_a_hand_computed_episode() -> None:
    # t = 0, 0.5, 1.0, 1.5, 2.0
    e = [1.0, 0.5, 0.2, 0.1, 0.1]
    tu = [10.0, -10.0, 0.0, 5.0]
    tr = [1.0, 1.0, 2.0, 0.0]
    sat = [True, True, False, False]
    m = _m(e, tu, tr, sat)
    assert m.rms_error_m == pytest.approx(math.sqrt((0.25 + 0.04 + 0.01 + 0.01) / 4))
    assert m.max_error_m == 1.0
    # settled: t >= 1.0 -> 0.2, 0.1, 0.1
    assert m.rms_error_settled_m == pytest.approx(math.sqrt((0.04 + 0.01 + 0.01) / 3))
    assert m.max_error_settled_m == pytest.approx(0.2)
    assert m.iae_m_s == pytest.approx((0.5 + 0.2 + 0.1 + 0.1) * 0.5)
    assert m.itae_m_s2 == pytest.approx((0.5 * 0.5 + 1.0 * 0.2 + 1.5 * 0.1 + 2.0 * 0.1) * 0.5)
    assert m.convergence_time_s == 1.5  # last sample >= 0.15 is at t = 1.0
    assert m.final_error_m == 0.1
    assert m.effort_u_n2s == pytest.approx((100 + 100 + 0 + 25) * 0.5)
    assert m.effort_r_n2m2s == pytest.approx((1 + 1 + 4 + 0) * 0.5)
    assert m.chattering_u_n == pytest.approx(20 + 10 + 5)
    assert m.chattering_r_nm == pytest.approx(0 + 1 + 2)
    assert m.saturated_fraction == 0.5
    assert m.success and m.length_steps == 4


def test_success_needs_the_full_horizon_and_small_settled_error() -> None:
    e, tu, tr, sat = [1.0, 0.5, 0.2, 0.1, 0.1], [0.0] * 4, [0.0] * 4, [False] * 4
    assert not _m(e, tu, tr, sat, horizon_steps=10).success
    assert not _m(e, tu, tr, sat, terminated=True, lost_track=True).success
    assert not _m(e, tu, tr, sat, success_bound_m=0.15).success


def test_convergence_time_definition() -> None:
    t = [0.0, 1.0, 2.0, 3.0]
    assert convergence_time(t, [0.0, 0.0, 0.0, 0.0], 0.1) == 0.0
    assert convergence_time(t, [1.0, 0.0, 1.0, 0.0], 0.1) == 3.0
    assert convergence_time(t, [1.0, 0.0, 0.0, 1.0], 0.1) == math.inf
    assert convergence_time(t, [1.0, -0.5, 0.05, -0.05], 0.1) == 2.0


def test_shape_errors() -> None:
    with pytest.raises(ValueError, match="K\\+1"):
        episode_metrics([1.0, 2.0], [1.0, 2.0], [1.0, 2.0], [False, False], 0.1, settle_s=0, eps_m=1,
                        success_bound_m=1, horizon_steps=2)


def test_iqm_hand_computed() -> None:
    assert iqm([1, 2, 3, 4]) == pytest.approx(2.5)  # middle two
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8]) == pytest.approx((3 + 4 + 5 + 6) / 4)
    # n = 5: quartiles at 1.25 and 3.75: weights 0.75, 1, 0.75 on 2, 3, 4
    assert iqm([5, 1, 4, 2, 3]) == pytest.approx((0.75 * 2 + 3 + 0.75 * 4) / 2.5)
    assert iqm([7.0]) == 7.0
    assert iqm([1, 2, 3, math.inf]) == pytest.approx(2.5)


def test_bootstrap_ci_is_reproducible_and_brackets_the_mean() -> None:
    x = np.random.default_rng(0).normal(3.0, 1.0, 200)
    lo, hi = bootstrap_ci(x)
    assert (lo, hi) == bootstrap_ci(x)
    assert lo < x.mean() < hi
    # about ±1.96 sigma/sqrt(n)
    assert (hi - lo) == pytest.approx(2 * 1.96 / math.sqrt(200), rel=0.2)
    assert bootstrap_ci([2.0, 2.0]) == (2.0, 2.0)


def test_aggregate_fields() -> None:
    a = aggregate([1.0, 2.0, 3.0, 4.0])
    assert a.mean == 2.5 and a.median == 2.5 and a.iqm == 2.5 and a.n == 4
    assert a.ci_low <= 2.5 <= a.ci_high
