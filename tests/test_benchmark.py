"""The benchmark API and CLI: normalisation, reproducibility, policy loading, errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from auv_gym.benchmark import get_suite, iqm, load_policy, run_benchmark, run_scenario
from auv_gym.benchmark.runner import kernel_seed
from auv_gym.cli import main
from auv_gym.config import build_config, default_family

FAST = ["paper_line", "random_calm", "lemniscate_disturbed"]


def test_reference_scores_one_and_scores_are_error_ratios() -> None:
    res = run_benchmark(["nftsm", "zero"], scenarios=FAST, episodes=3, progress=False)
    assert res.scores["NFTSM"]["suite_score"] == 1.0
    for s in FAST:
        ref = res.runs[("NFTSM", s)].score_error_m.mean()
        pol = res.runs[("zero", s)].score_error_m.mean()
        assert res.scores["zero"]["scenarios"][s]["score"] == pytest.approx(ref / pol)
    per = [res.scores["zero"]["scenarios"][s]["score"] for s in FAST]
    assert res.scores["zero"]["suite_score"] == pytest.approx(iqm(per))
    lo, hi = res.scores["zero"]["ci_low"], res.scores["zero"]["ci_high"]
    assert lo <= res.scores["zero"]["suite_score"] <= hi
    # the zero action loses track everywhere but on nothing it could follow
    assert res.scores["zero"]["suite_score"] < 0.2


def test_scores_are_bit_for_bit_reproducible() -> None:
    a = run_benchmark(["ntsmc", "random"], scenarios=FAST, episodes=2, progress=False).to_json()
    b = run_benchmark(["ntsmc", "random"], scenarios=FAST, episodes=2, progress=False).to_json()
    assert a == b
    json.loads(a)  # strict JSON (no NaN/inf literals)


def test_episode_matches_the_gymnasium_env_with_the_same_seed() -> None:
    import gymnasium as gym

    import auv_gym

    scen = get_suite(scenarios=["random_disturbed"])[0]
    run = run_scenario(scen, load_policy("nftsm"), episodes=2)
    env = gym.make("auv_gym/Tracking-v0", **scen.env_kwargs)
    ctrl = auv_gym.NFTSM(env)
    obs, info = env.reset(seed=run.seeds[1])
    errs = [info["pos_error"]]
    done = False
    start = True
    while not done:
        a, _ = ctrl.predict(obs, episode_start=np.array([start]))
        start = False
        obs, _, term, trunc, info = env.step(a)
        errs.append(info["pos_error"])
        done = term or trunc
    np.testing.assert_array_equal(run.errors[1, : len(errs)], np.array(errs))
    assert kernel_seed(5) == kernel_seed(5) != kernel_seed(6)


def test_metrics_cover_every_episode_and_suite_is_split() -> None:
    suite = get_suite()
    assert {s.split for s in suite} == {"paper", "in_distribution", "heldout"}
    names = [s.name for s in suite]
    for shape in ("circle", "lemniscate", "lawnmower", "random"):
        assert f"{shape}_calm" in names and f"{shape}_disturbed" in names
    # evaluation seeds never overlap the training/tuning range, nor each other
    seeds = [x for s in suite for x in s.seeds()]
    assert min(seeds) >= 10_000 and len(seeds) == len(set(seeds))


def test_callable_and_predictor_policies() -> None:
    def zero(obs: np.ndarray) -> np.ndarray:
        return np.zeros((obs.shape[0], 2), dtype=np.float32)

    class Pred:
        name = "pred"

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((obs.shape[0], 2), dtype=np.float32), state

    res = run_benchmark([zero, Pred()], scenarios=["paper_line"], progress=False)
    assert res.scores["zero"]["suite_score"] == res.scores["pred"]["suite_score"]


def test_bad_policy_output_raises() -> None:
    def bad(obs: np.ndarray) -> np.ndarray:
        return np.full((obs.shape[0], 2), np.nan, dtype=np.float32)

    with pytest.raises(ValueError, match="non-finite"):
        run_benchmark([bad], scenarios=["paper_line"], progress=False)


@pytest.mark.parametrize(("spec", "match"), [("nfstm", "unknown policy"), ("missing.zip", "does not exist"),
                                             ("os:nonexistent_attr", "cannot import")])
def test_unknown_policies_raise(spec: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        load_policy(spec)


def test_unknown_suite_and_scenario_raise() -> None:
    with pytest.raises(ValueError, match="unknown suite"):
        get_suite("v9")
    with pytest.raises(ValueError, match="unknown scenarios"):
        get_suite("v0", ["paper_lin"])


def test_unreadable_model_file(tmp_path) -> None:
    p = tmp_path / "junk.zip"
    p.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable"):
        load_policy(str(p))


def test_sb3_model_with_vecnormalize_is_scored(tmp_path) -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import auv_gym

    venv = VecNormalize(DummyVecEnv([lambda: auv_gym.TrackingEnv(horizon_s=2.0)]))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(128)
    folder = tmp_path / "agent"
    folder.mkdir()
    model.save(str(folder / "model.zip"))
    venv.save(str(folder / "vecnormalize.pkl"))
    spec = load_policy(str(folder / "model.zip"))
    assert spec.kind == "sb3"
    res = run_benchmark([spec], scenarios=["paper_line"], progress=False)
    assert math.isfinite(res.scores["agent"]["suite_score"])  # named after its folder
    # the normalisation statistics are applied, through either inference: the policy acts as
    # the model on normalised observations
    venv.training = False
    obs = np.random.default_rng(0).normal(0.0, 3.0, (16, 17)).astype(np.float32)
    want, _ = model.predict(np.asarray(venv.normalize_obs(obs), dtype=np.float32), deterministic=True)
    start = np.zeros(16, dtype=np.bool_)
    for inference in ("portable", "torch"):
        got = spec.build({}, 0, inference).act(obs, start)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-4 if inference == "portable" else 0)


def test_cli_writes_results(tmp_path, capsys) -> None:
    out = tmp_path / "bench"
    rc = main(["bench", "--policy", "nftsm", "--policy", "zero", "--scenarios", "paper_line,circle_calm",
               "--episodes", "2", "--out", str(out), "--no-progress"])
    assert rc == 0
    for f in ("results.json", "scoreboard.csv", "scoreboard.md", "trajectories.png", "errors.png", "scores.png"):
        assert (out / f).stat().st_size > 100, f
    assert "Scoreboard" in capsys.readouterr().out


def test_cli_reports_bad_names(tmp_path, capsys) -> None:
    assert main(["bench", "--policy", "nope", "--out", str(tmp_path), "--no-progress"]) == 2
    assert "unknown policy" in capsys.readouterr().err
    assert main(["bench", "--scenarios", "nope", "--out", str(tmp_path), "--no-progress"]) == 2


def test_suite_record_is_the_committed_one_byte_for_byte() -> None:
    """The scenarios of the committed benchmark record serialise exactly as the suite does now,
    key order included: the configuration that comes back from the kernel
    (``default_family()``, merged into ``random_fast``) keeps the schema's field order, so
    ``auv-gym bench`` rewrites ``results.json`` byte for byte."""
    path = Path(__file__).resolve().parents[1] / "baselines" / "results" / "bench" / "results.json"
    committed = json.loads(path.read_text(encoding="utf-8"))["scenarios"]
    assert json.dumps(committed, indent=1) == json.dumps([s.to_dict() for s in get_suite()], indent=1)
    fast = next(s for s in committed if s["name"] == "random_fast")
    assert list(fast["env_kwargs"]["trajectory"]["family"]) == list(default_family())
    assert list(default_family())[:2] == ["speed_min_m_s", "speed_max_m_s"]  # the schema's order, not sorted


def test_validation_suite_is_the_suite_on_seeds_below_the_evaluation_seeds() -> None:
    from auv_gym.benchmark.suite import EVAL_SEED_BASE, get_suite

    ev, val = get_suite("v0"), get_suite("v0-validation")
    assert [s.name for s in val] == [s.name for s in ev]
    seen: set[int] = set()
    for a, b in zip(ev, val, strict=True):
        assert b.env_kwargs == a.env_kwargs and b.split == a.split and b.episodes == min(a.episodes, 8)
        seeds = set(b.seeds())
        # below every evaluation seed, and no two scenarios share one
        assert max(seeds) < EVAL_SEED_BASE and not seeds & seen
        seen |= seeds


def test_suite_v1_is_suite_v0_on_the_portable_numerics() -> None:
    """Suite v1 (the default) is suite v0's scenarios, seeds, episodes and settings with
    ``numerics = "portable"``; the robustness study's base is its calm random scenario."""
    from auv_gym import robustness
    from auv_gym.benchmark import DEFAULT_SUITE

    assert DEFAULT_SUITE == "v2" and [s.name for s in get_suite()] == [s.name for s in get_suite("v2")]
    for name in ("v1", "v1-validation"):
        old, new = get_suite(name.replace("v1", "v0")), get_suite(name)
        for a, b in zip(old, new, strict=True):
            assert "numerics" not in a.env_kwargs  # v0: the legacy default of task version 0
            assert b.env_kwargs == {**a.env_kwargs, "numerics": "portable"}
            assert (b.name, b.split, b.seeds(), b.settle_s, b.eps_m, b.success_bound_m) == (
                a.name, a.split, a.seeds(), a.settle_s, a.eps_m, a.success_bound_m)
    calm = get_suite(scenarios=["random_calm"])[0]
    assert build_config(**robustness._base_kwargs()) == build_config(**calm.env_kwargs)
    assert run_benchmark(["zero"], scenarios=["paper_line"], progress=False).suite == "v2"


def test_suite_v2_is_suite_v1_with_the_portable_agent_inference() -> None:
    """Suite v2 (the default) changes only how a learned agent's network is evaluated: the
    same scenarios, and the controllers' episodes the same bits as under v1."""
    for name in ("v2", "v2-validation"):
        old, new = get_suite(name.replace("v2", "v1")), get_suite(name)
        for a, b in zip(old, new, strict=True):
            assert (a.agent_inference, b.agent_inference) == ("torch", "portable")
            assert b.to_dict() == a.to_dict()
    scen = ["paper_circle", "random_disturbed"]
    a = run_benchmark(["nftsm", "ntsmc"], suite="v1", scenarios=scen, episodes=3, progress=False)
    b = run_benchmark(["nftsm", "ntsmc"], suite="v2", scenarios=scen, episodes=3, progress=False)
    assert (a.suite, b.suite) == ("v1", "v2")
    for key, ra in a.runs.items():
        np.testing.assert_array_equal(b.runs[key].errors, ra.errors)
        assert b.runs[key].metrics == ra.metrics


def test_suites_v0_and_v1_differ_only_in_the_last_bits() -> None:
    """The numerics change the random draws in the last bits only: the same episodes, the same
    metrics to 1e-9, and a fixed start on a fixed reference draws nothing, so it is identical."""
    scen = ["paper_line", "random_disturbed", "circle_calm"]
    a = run_benchmark(["ntsmc"], suite="v0", scenarios=scen, episodes=3, progress=False)
    b = run_benchmark(["ntsmc"], suite="v1", scenarios=scen, episodes=3, progress=False)
    for (key, ra), (key_b, rb) in zip(sorted(a.runs.items()), sorted(b.runs.items()), strict=True):
        assert key == key_b and ra.seeds == rb.seeds
        np.testing.assert_allclose(rb.score_error_m, ra.score_error_m, rtol=1e-9, atol=0)
        np.testing.assert_allclose(rb.errors, ra.errors, rtol=1e-7, atol=1e-9)
    np.testing.assert_array_equal(b.runs[("NTSMC", "paper_line")].errors, a.runs[("NTSMC", "paper_line")].errors)


def test_the_error_curves_quantiles_are_numpy_s_nanquantile_bit_for_bit() -> None:
    # the plots' interquartile band: episodes end at different steps, so columns hold different
    # numbers of values (NaN after the end); the grouped computation must give nanquantile's bits
    import warnings

    from auv_gym.benchmark.report import _nanquantile_columns

    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(200):
        n_ep, n_steps = int(rng.integers(1, 70)), int(rng.integers(1, 60))
        e = rng.lognormal(size=(n_ep, n_steps)) * rng.choice([1e-3, 1.0, 1e3])
        for i, end in enumerate(rng.integers(0, n_steps + 1, size=n_ep)):
            e[i, end:] = np.nan
        for q in (0.1, 0.25, 0.5, 0.75, 0.9):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns
                want = np.nanquantile(e, q, axis=0)
            assert np.array_equal(_nanquantile_columns(e, q), want, equal_nan=True)
            checked += int(np.isfinite(want).sum())
    assert checked > 10_000
