"""The spread across training seeds of each shipped config (issue 17): from the committed
benchmark results, the IQM of every (seed, scenario) score of a config's seeds, with a 95 %
bootstrap CI over seeds and scenarios, beside the median and range of its seeds' suite scores.

A config's seeds are the shipped agents named ``<config>_seed<k>``. The scores are the bench's
normalised per-scenario scores (RMS error of the tuned NFTSM / RMS error of the policy). The CI
resamples, per draw, the scenarios with replacement and, independently for each scenario, the
seeds with replacement (rliable's stratified bootstrap over runs, with the tasks resampled too),
2000 draws from a fixed seed. Configs with one seed are listed without an aggregate.

Usage:

    python baselines/seed_spread.py [RESULTS_JSON] [OUT_MD]

(default: ``baselines/results/bench/results.json`` and ``seed_spread.md`` beside it).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

from auv_gym.metrics import iqm

ROOT = Path(__file__).resolve().parent
_SEEDED = re.compile(r"(.+)_seed(\d+)")


def config_groups(policies: list[str]) -> dict[str, list[str]]:
    """The policies named ``<config>_seed<k>``, grouped by config, seeds in order."""
    groups: dict[str, list[tuple[int, str]]] = {}
    for p in policies:
        m = _SEEDED.fullmatch(p)
        if m is not None:
            groups.setdefault(m.group(1), []).append((int(m.group(2)), p))
    return {c: [p for _, p in sorted(v)] for c, v in sorted(groups.items())}


def seed_spread(scores: np.ndarray, *, n_boot: int = 2000, seed: int = 0) -> dict[str, float]:
    """IQM of a ``(seeds, scenarios)`` score matrix with its 95 % bootstrap CI over seeds and
    scenarios (see the module's docs)."""
    n_seeds, n_sc = scores.shape
    rng = np.random.default_rng(seed)
    boot = np.empty(n_boot)
    for b in range(n_boot):
        cols = np.asarray(rng.integers(0, n_sc, size=n_sc)).reshape(1, n_sc)
        rows = np.asarray(rng.integers(0, n_seeds, size=(n_seeds, n_sc)))
        boot[b] = iqm(scores[rows, cols].ravel())
    return {"iqm": iqm(scores.ravel()), "ci_low": float(np.quantile(boot, 0.025)),
            "ci_high": float(np.quantile(boot, 0.975))}


def table(res: dict[str, Any]) -> tuple[str, list[dict[str, Any]]]:
    scenarios = [s["name"] for s in res["scenarios"]]
    rows = []
    for config, members in config_groups(list(res["scores"])).items():
        suite = [float(res["scores"][p]["suite_score"]) for p in members]
        row: dict[str, Any] = {"config": config, "seeds": len(members), "suite_scores": suite,
                               "median": float(np.median(suite))}
        if len(members) > 1:
            m = np.array([[float(res["scores"][p]["scenarios"][s]["score"]) for s in scenarios] for p in members])
            row.update(seed_spread(m))
        rows.append(row)
    rows.sort(key=lambda r: -r.get("iqm", -1.0))
    lines = ["| config | seeds | IQM over seeds and scenarios [95 % CI] | median suite score of its seeds | "
             "suite scores |", "|---|---|---|---|---|"]
    for r in rows:
        agg = f"{r['iqm']:.3f} [{r['ci_low']:.3f}, {r['ci_high']:.3f}]" if "iqm" in r else "(one seed)"
        lines.append(f"| {r['config']} | {r['seeds']} | {agg} | {r['median']:.3f} | "
                     + ", ".join(f"{x:.3f}" for x in r["suite_scores"]) + " |")
    return "\n".join(lines) + "\n", rows


def main(argv: list[str]) -> int:
    src = Path(argv[0]) if argv else ROOT / "results" / "bench" / "results.json"
    out = Path(argv[1]) if len(argv) > 1 else src.with_name("seed_spread.md")
    md, _ = table(json.loads(src.read_text()))
    out.write_text("### Spread across training seeds (suite " + json.loads(src.read_text())["suite"]
                   + "; `python baselines/seed_spread.py`)\n\n" + md)
    print(md, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
