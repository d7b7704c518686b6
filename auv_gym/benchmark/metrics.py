"""The benchmark's per-episode metrics and their aggregation over seeds: those of
:mod:`auv_gym.metrics` (the one implementation, a leaf module that the vector env's
``evaluate_baseline`` uses too), under the benchmark's name."""

from __future__ import annotations

from auv_gym.metrics import (
    Aggregate,
    EpisodeMetrics,
    aggregate,
    bootstrap_ci,
    convergence_time,
    episode_metrics,
    iqm,
    record_metrics,
    saturated_steps,
)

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
