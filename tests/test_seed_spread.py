"""The spread across training seeds (baselines/seed_spread.py): the IQM over seeds and
scenarios with its bootstrap CI, and the committed table regenerating from the committed
benchmark results."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _module() -> ModuleType:
    spec = importlib.util.spec_from_file_location("seed_spread", ROOT / "baselines" / "seed_spread.py")
    if spec is None or spec.loader is None:
        raise AssertionError("cannot load baselines/seed_spread.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_configs_group_their_seeds_in_order() -> None:
    m = _module()
    got = m.config_groups(["ppo_v3_seed2", "NFTSM", "ppo_v3_seed0", "sac_seed0", "ppo_v3_seed10", "zero"])
    assert got == {"ppo_v3": ["ppo_v3_seed0", "ppo_v3_seed2", "ppo_v3_seed10"], "sac": ["sac_seed0"]}


def test_the_aggregate_is_the_iqm_of_every_seed_and_scenario_with_a_ci_around_it() -> None:
    m = _module()
    # every seed the same: resampling seeds changes nothing; the CI comes from the scenarios
    same = np.tile(np.arange(1.0, 9.0), (3, 1))
    r = m.seed_spread(same)
    assert r["iqm"] == 4.5 and r["ci_low"] < 4.5 < r["ci_high"]
    const = np.full((3, 8), 0.7)
    assert np.allclose(list(m.seed_spread(const).values()), 0.7, rtol=0, atol=1e-12)
    # one bad seed out of three pulls the pooled IQM down and widens the CI to include it
    rng = np.random.default_rng(1)
    good = 1.0 + 0.01 * rng.standard_normal((2, 13))
    bad = 0.5 + 0.01 * rng.standard_normal((1, 13))
    r = m.seed_spread(np.vstack([good, bad]))
    assert 0.5 < r["ci_low"] < r["iqm"] < 1.0 <= r["ci_high"] + 0.02
    # fixed seed: the same CI every time
    assert m.seed_spread(np.vstack([good, bad])) == r


def test_the_committed_table_regenerates_from_the_committed_results(tmp_path: Path) -> None:
    m = _module()
    out = tmp_path / "seed_spread.md"
    assert m.main([str(ROOT / "baselines/results/bench/results.json"), str(out)]) == 0
    assert out.read_text() == (ROOT / "baselines/results/bench/seed_spread.md").read_text()
