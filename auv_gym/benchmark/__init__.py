"""The benchmark: a versioned scenario suite, control-engineering metrics, normalised scores
against the tuned NFTSM, and reports. ``auv-gym bench`` is its command line.

>>> from auv_gym.benchmark import run_benchmark
>>> result = run_benchmark(["nftsm", "zero"], scenarios=["paper_line"], progress=False)
>>> round(result.scores["NFTSM"]["suite_score"], 6)
1.0
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auv_gym.benchmark.metrics import EpisodeMetrics, aggregate, episode_metrics, iqm
from auv_gym.benchmark.policies import PolicySpec, from_object, load_policy
from auv_gym.benchmark.runner import MAX_EPISODES, ScenarioRun, check_episodes, run_scenario, score_runs
from auv_gym.benchmark.suite import DEFAULT_SUITE, SUITES, Scenario, get_suite
from auv_gym.controllers import TUNED_VERSION

__all__ = [
    "DEFAULT_SUITE",
    "MAX_EPISODES",
    "SUITES",
    "BenchmarkResult",
    "EpisodeMetrics",
    "PolicySpec",
    "Scenario",
    "aggregate",
    "episode_metrics",
    "from_object",
    "get_suite",
    "iqm",
    "load_policy",
    "run_benchmark",
    "run_scenario",
]

#: The score reference: the tuned NFTSM, the newest tuned presets
#: (:data:`auv_gym.controllers.TUNED_VERSION`; its score is 1.0 by definition).
REFERENCE = "nftsm"


def _clean(x: Any) -> Any:
    """JSON-safe copy: inf/nan become strings so the output is strict JSON."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return x


@dataclass
class BenchmarkResult:
    """Plain-data results: per (policy, scenario) aggregates and episodes, and the scores."""

    suite: str
    policies: list[str]
    scenarios: list[dict[str, Any]]
    #: policy -> scenario -> metric -> aggregate dict
    summary: dict[str, dict[str, dict[str, Any]]]
    #: policy -> scenario -> list of per-episode metric dicts
    episodes: dict[str, dict[str, list[dict[str, Any]]]]
    #: For each policy, a dict with ``suite_score``, ``ci_low``, ``ci_high`` and ``scenarios``
    #: (the score of each scenario).
    scores: dict[str, Any]
    runs: dict[tuple[str, str], ScenarioRun] = field(repr=False, default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d = {
            "suite": self.suite,
            "reference": f"NFTSM (tuned gains, version {TUNED_VERSION})",
            "policies": self.policies,
            "scenarios": self.scenarios,
            "scores": self.scores,
            "summary": self.summary,
            "episodes": self.episodes,
        }
        cleaned: dict[str, Any] = _clean(d)
        return cleaned

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1, sort_keys=False, allow_nan=False)

    def write(self, out: str | Path, plots: bool = True) -> list[Path]:
        """Writes results.json, scoreboard.csv, scoreboard.md and (optionally) PNG plots."""
        from auv_gym.benchmark.report import write_report

        return write_report(self, Path(out), plots=plots)


def run_benchmark(
    policies: Sequence[str | PolicySpec | Any],
    suite: str = DEFAULT_SUITE,
    scenarios: Sequence[str] | None = None,
    episodes: int | None = None,
    progress: bool = True,
    backend: Any = None,
) -> BenchmarkResult:
    """Scores ``policies`` (specs, names accepted by :func:`load_policy`, or Python objects) on
    a suite. The tuned NFTSM is always run as the score reference. ``backend``: ``None`` runs
    here; a ``auv_gym.distributed.ray_backend.RayBackend`` runs the episodes as Ray tasks
    (bit-identical results).

    Raises:
        ValueError: unknown suite, scenario or policy name; unreadable model file; ``episodes``
            outside ``[1, MAX_EPISODES]`` (checked before anything runs).
    """
    check_episodes(episodes)
    specs: list[PolicySpec] = []
    for p in policies:
        if isinstance(p, PolicySpec):
            specs.append(p)
        elif isinstance(p, str):
            specs.append(load_policy(p))
        else:
            name = getattr(p, "name", None) or getattr(p, "__name__", None) or type(p).__name__
            specs.append(from_object(p, name=str(name)))
    ref = load_policy(REFERENCE)
    if ref.name not in [s.name for s in specs]:
        specs.insert(0, ref)
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise ValueError(f"policy names must be unique, got {names}")
    scen = get_suite(suite, list(scenarios) if scenarios is not None else None)
    jobs = [(p, s) for p in specs for s in scen]
    runs: dict[tuple[str, str], ScenarioRun] = {}
    if backend is not None:
        runs = backend.run_scenarios([((p.name, s.name), s, p) for p, s in jobs], episodes, progress=progress,
                                     desc="bench")
        jobs = []
    it: Any = jobs
    if progress and jobs:
        from tqdm import tqdm

        it = tqdm(jobs, desc="bench", unit="run", leave=False)
    for p, s in it:
        if progress:
            it.set_postfix_str(f"{p.name} / {s.name}")
        runs[(p.name, s.name)] = run_scenario(s, p, episodes)
    scen_names = [s.name for s in scen]
    summary = {p: {s: runs[(p, s)].summary() for s in scen_names} for p in names}
    eps = {p: {s: [dict(m.to_dict(), seed=seed, score_error_m=float(runs[(p, s)].score_error_m[i]))
                   for i, (m, seed) in enumerate(zip(runs[(p, s)].metrics, runs[(p, s)].seeds, strict=True))]
               for s in scen_names} for p in names}
    scores = score_runs(runs, ref.name, names, scen_names)
    return BenchmarkResult(suite=suite, policies=names, scenarios=[s.to_dict() for s in scen], summary=summary,
                           episodes=eps, scores=scores, runs=runs)
