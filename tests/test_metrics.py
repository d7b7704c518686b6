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
    # rliable's IQM: int(n / 4) values cut from each end, the rest averaged
    assert iqm([1, 2, 3, 4]) == pytest.approx(2.5)  # middle two
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8]) == pytest.approx((3 + 4 + 5 + 6) / 4)
    # n = 5: one cut from each end (no fractional weights)
    assert iqm([5, 1, 4, 2, 3]) == pytest.approx(3.0)
    # n = 13 (the suite's scenarios): 3 cut from each end, 7 averaged
    assert iqm(list(range(13))) == pytest.approx(6.0)
    assert iqm([10, 0, 0, 0, 1, 2, 3, 4, 5, 6, 20, 30, 40]) == pytest.approx((1 + 2 + 3 + 4 + 5 + 6 + 10) / 7)
    assert iqm([7.0]) == 7.0
    assert iqm([1.0, 9.0]) == 5.0  # n < 4: nothing cut
    assert iqm([1, 2, 3, math.inf]) == pytest.approx(2.5)
    assert math.isnan(iqm([]))


def test_iqm_is_rliables_definition_bit_for_bit() -> None:
    """rliable's ``metrics.aggregate_iqm`` is ``scipy.stats.trim_mean(scores, 0.25, axis=None)``
    over the flattened scores; auv_gym's IQM equals it exactly, for every size and for
    matrices (runs x tasks)."""
    from scipy.stats import trim_mean

    rng = np.random.default_rng(7)
    for n in [*range(1, 40), 64, 100, 1001]:
        x = rng.lognormal(0.0, 1.0, n)
        assert iqm(x) == float(trim_mean(x, 0.25, axis=None)), n
    m = rng.normal(size=(5, 13))
    assert iqm(m) == float(trim_mean(m, 0.25, axis=None))
    # the case: NFTSM with the paper gains on suite v0 before this change, 13 scenario
    # scores of baselines/results/bench/results.json at the time; rliable gives 0.8987, the old
    # fractional-weight IQM gave 0.9012
    scores = [1.0163900668345724, 0.7775579306262398, 0.8747843353049709, 0.9734631864897441,
              0.953384262259955, 0.9565020710357935, 0.7784523490605684, 0.9526658566223293,
              0.9422414854797051, 0.95275601392519, 0.8364513391566841, 0.24600304901678605,
              0.7135436691955626]
    assert round(iqm(scores), 4) == 0.8987 == round(float(trim_mean(scores, 0.25)), 4)
    v = np.sort(scores)
    w = np.array([0, 0, 0, 0.75, 1, 1, 1, 1, 1, 0.75, 0, 0, 0])  # the old weights at n = 13
    assert round(float(w @ v / w.sum()), 4) == 0.9012


def test_bootstrap_ci_is_reproducible_and_brackets_the_mean() -> None:
    x = np.random.default_rng(0).normal(3.0, 1.0, 200)
    lo, hi = bootstrap_ci(x)
    assert (lo, hi) == bootstrap_ci(x)
    assert lo < x.mean() < hi
    # about ±1.96 sigma/sqrt(n)
    assert (hi - lo) == pytest.approx(2 * 1.96 / math.sqrt(200), rel=0.2)
    assert bootstrap_ci([2.0, 2.0]) == (2.0, 2.0)


@pytest.mark.parametrize("n", [2, 7, 8, 9, 16, 31, 32, 127, 128, 129, 300])
def test_the_bootstrap_of_the_mean_is_the_per_resample_loop_bit_for_bit(n: int) -> None:
    # bootstrap_ci reduces the resamples of np.mean in one call; every committed interval was
    # made by the loop over resamples, so the two must agree to the last bit, at the episode
    # counts of the suite (1-32) and past numpy's pairwise block (128)
    x = np.random.default_rng(n).lognormal(0.0, 2.0, n)
    idx = np.random.default_rng(5).integers(0, n, size=(2000, n))
    a = (1.0 - 0.95) / 2  # as bootstrap_ci forms it (not quite 0.025)

    def interval(stats: list[float]) -> tuple[float, float]:
        return (float(np.quantile(stats, a)), float(np.quantile(stats, 1 - a)))

    assert bootstrap_ci(x, seed=5) == interval([np.mean(x[i]) for i in idx])
    # any other statistic still goes through the loop
    assert bootstrap_ci(x, np.median, seed=5) == interval([np.median(x[i]) for i in idx])


def test_aggregate_fields() -> None:
    a = aggregate([1.0, 2.0, 3.0, 4.0])
    assert a.mean == 2.5 and a.median == 2.5 and a.iqm == 2.5 and a.n == 4
    assert a.ci_low <= 2.5 <= a.ci_high


class _PythonLoop:
    """A built baseline behind a plain ``act``: the runner steps it from Python."""

    def __init__(self, built: object) -> None:
        self._built = built

    def act(self, obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        return self._built.act(obs, episode_start)  # type: ignore[attr-defined]


@pytest.mark.parametrize(("policy", "scenario", "changes"), [
    ("nftsm", "random_disturbed", {}),
    ("ntsmc", "lawnmower_calm", {}),
    # 70 envs (chunks of 8 and a remainder, two threads' worth) and early ends: lost track at
    # 0.6 m with the paper gains on a fast random reference
    ("nftsm-paper", "random_fast", {"lost_track_m": 0.6}),
])
def test_the_rust_rollout_records_the_runners_python_loop_bit_for_bit(policy: str, scenario: str,
                                                                      changes: dict[str, float]) -> None:
    """One definition of the episode metrics (``episode_metrics``, on the runner's record):
    the benchmark plays its built-in controllers in Rust (``baseline_rollout``), whose record
    is the Python loop's, every array and the plotted path bit for bit."""
    import dataclasses

    from auv_gym.benchmark.policies import load_policy
    from auv_gym.benchmark.runner import Rollout, baseline_rollout, rollout, scenario_config
    from auv_gym.benchmark.suite import get_suite

    sc = get_suite("v0", [scenario])[0]
    cfg = {**scenario_config(sc), **changes}
    seeds = sc.seeds(70 if changes else 9)
    spec = load_policy(policy)
    built = spec.build(cfg, sc.seed_base)
    py = rollout(cfg, seeds, _PythonLoop(built), policy)
    rust = rollout(cfg, seeds, spec.build(cfg, sc.seed_base), policy)
    direct = baseline_rollout(cfg, seeds, built.baseline_params)  # type: ignore[attr-defined]
    for f in dataclasses.fields(Rollout):
        want = np.asarray(getattr(py, f.name))
        for got in (rust, direct):
            g = np.asarray(getattr(got, f.name))
            assert g.dtype == want.dtype and g.shape == want.shape and g.tobytes() == want.tobytes(), f.name
    if changes:
        assert py.terminated.sum() >= 5 and py.lost_track.sum() >= 5 and (py.length < py.horizon_steps).sum() >= 5
    assert py.saturated.any()
    kw = {"settle_s": sc.settle_s, "eps_m": sc.eps_m, "success_bound_m": sc.success_bound_m}
    assert py.metrics(**kw) == rust.metrics(**kw)


def test_evaluate_baseline_reports_the_benchmark_metrics_of_the_same_episodes() -> None:
    """``TrackingVectorEnv.evaluate_baseline`` computes the metrics by ``episode_metrics`` from
    the Rust record: the benchmark runner's numbers for the same episodes, exactly."""
    from auv_gym.benchmark.runner import rollout
    from auv_gym.controllers import NFTSM, controller_params
    from auv_gym.envs.vector import EVAL_NAMES, RECORD_NAMES, TrackingVectorEnv

    venv = TrackingVectorEnv(5, trajectory="random", disturbance="random", horizon_s=6.0, num_threads=1)
    params = controller_params("nftsm", "paper_case1")
    st = venv.evaluate_baseline(params, seed=40, settle_s=2.0, record=True)
    assert set(st) == {*EVAL_NAMES, *RECORD_NAMES}
    cfg = venv.config
    ctrl = NFTSM.from_config(cfg, gains="paper_case1")

    class _Act:
        @staticmethod
        def act(obs: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
            return ctrl.predict(obs, episode_start=episode_start)[0]

    ro = rollout(cfg, list(range(40, 45)), _Act(), "nftsm")
    ms = ro.metrics(settle_s=2.0, eps_m=0.1, success_bound_m=0.5)
    for i, m in enumerate(ms):
        for name, value in m.to_dict().items():
            assert st[name][i, 0] == value, (name, i)
        assert st["return"][i, 0] == ro.returns[i]
    assert st["pos_error"][:, 0].tobytes() == ro.errors.tobytes()
    assert st["tau_u"][:, 0].tobytes() == ro.tau_u.tobytes()
    # the paper's gains saturate at 20 Hz: the saturated fraction is compared on real values
    assert np.all(st["saturated_fraction"] > 0)
    # two episodes per env: the first is the one-episode run's, the second another
    two = venv.evaluate_baseline(params, seed=40, settle_s=2.0, episodes_per_env=2)
    assert two["rms_error_m"][:, 0].tobytes() == st["rms_error_m"][:, 0].tobytes()
    assert not np.array_equal(two["rms_error_m"][:, 0], two["rms_error_m"][:, 1])
