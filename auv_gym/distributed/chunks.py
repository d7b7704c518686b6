"""Splitting one scenario run into chunks of episodes and merging them back, bit for bit.

Episode ``j`` of a scenario is fixed by its seed (``scenario.seeds()[j]``): the kernel simulates
every episode of a batch independently, so a batch of episodes ``[a, b)`` gives exactly the
per-episode numbers of the same rows of the full batch. What can couple rows is the *policy*:

- the policies whose :meth:`~auv_gym.benchmark.PolicySpec.rows_independent` is true for the
  scenario's :attr:`~auv_gym.benchmark.Scenario.agent_inference` act row by row: a chunk runs
  only its rows. These are the built-in baselines (``kind == "baseline"``) and, under the
  portable inference (suite v2), the SB3 agents whose network it covers;
- the references (``kind == "reference"``: ``zero``, ``random``) are cheap but ``random`` draws
  one ``(n, 2)`` array per step from one generator: a chunk runs the policy on the full width
  (``n`` rows, its own observations in its rows) and keeps its rows, so it sees the same draws;
- any other policy (SB3 models acting through torch, Python callables) runs as one chunk per
  scenario: a batched network's floating-point result may depend on the batch size (the BLAS
  kernel it picks), and a Python policy may keep state across rows. Such runs still spread over
  scenarios, grid points and policies.

The per-scenario seed that ``PolicySpec.build`` receives is the scenario's, in every chunk.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_gym.benchmark.policies import BuiltPolicy, PolicySpec
from auv_gym.benchmark.runner import ScenarioRun, run_scenario
from auv_gym.benchmark.suite import Scenario

__all__ = ["chunk_bounds", "merge_chunks", "run_chunk"]

#: policy kinds that a chunk runs on the full batch width, keeping its rows
FULL_WIDTH = ("reference",)


def chunk_bounds(spec: PolicySpec, n_episodes: int, episodes_per_task: int,
                 inference: str = "torch") -> list[tuple[int, int]]:
    """The ``[start, stop)`` episode ranges the run of ``spec`` on ``n_episodes`` is split into,
    for a scenario whose learned agents act through ``inference`` (its
    :attr:`~auv_gym.benchmark.Scenario.agent_inference`)."""
    if episodes_per_task < 1:
        raise ValueError(f"invalid episodes_per_task = {episodes_per_task!r}: must be a positive integer")
    if not (spec.rows_independent(inference) or spec.kind in FULL_WIDTH):
        return [(0, n_episodes)]
    return [(a, min(a + episodes_per_task, n_episodes)) for a in range(0, n_episodes, episodes_per_task)]


class _FullWidth:
    """Runs a policy built for ``total`` rows on a chunk ``[start, stop)``: the chunk's
    observations go in their rows, zeros elsewhere; only the chunk's rows of the action are kept."""

    def __init__(self, inner: BuiltPolicy, start: int, stop: int, total: int) -> None:
        self._inner = inner
        self._start, self._stop, self._total = start, stop, total
        self.obs_dim: int | None = getattr(inner, "obs_dim", None)

    def act(self, obs: NDArray[np.float32], episode_start: NDArray[np.bool_]) -> NDArray[np.float32]:
        full = np.zeros((self._total, obs.shape[1]), dtype=obs.dtype)
        full[self._start : self._stop] = obs
        es = np.zeros(self._total, dtype=np.bool_)
        es[self._start : self._stop] = episode_start
        out: NDArray[np.float32] = np.asarray(self._inner.act(full, es))[self._start : self._stop]
        return out


def run_chunk(scenario: Scenario, spec: PolicySpec, episodes: int | None, start: int, stop: int) -> ScenarioRun:
    """Episodes ``[start, stop)`` of ``run_scenario(scenario, spec, episodes)``, the same numbers."""
    seeds = scenario.seeds(episodes)
    total = len(seeds)
    if not 0 <= start < stop <= total:
        raise ValueError(f"invalid chunk [{start}, {stop}) of {total} episodes")
    if (start, stop) == (0, total):
        return run_scenario(scenario, spec, episodes)
    full_width = spec.kind in FULL_WIDTH
    if not (full_width or spec.rows_independent(scenario.agent_inference)):
        raise ValueError(f"policy {spec.name!r} (kind {spec.kind!r}) cannot be split into chunks of episodes")
    seed_base = scenario.seed_base

    def build(config: dict[str, Any], _seed: int, inference: str) -> BuiltPolicy:
        inner = spec.build(config, seed_base, inference)
        return _FullWidth(inner, start, stop, total) if full_width else inner

    sub = dataclasses.replace(scenario, seed_base=seeds[start], episodes=stop - start)
    run = run_scenario(sub, PolicySpec(spec.name, build, spec.kind, inference_aware=True), stop - start)
    if run.seeds != seeds[start:stop]:  # the suite's seeds are consecutive; a chunk must keep them
        raise ValueError(f"chunk seeds {run.seeds} differ from the scenario's {seeds[start:stop]}")
    return run


def merge_chunks(parts: Sequence[ScenarioRun]) -> ScenarioRun:
    """One ``ScenarioRun`` from its chunks in episode order (the path is episode 0's)."""
    if not parts:
        raise ValueError("no chunks to merge")
    if len(parts) == 1:
        return parts[0]
    first = parts[0]
    return ScenarioRun(
        scenario=first.scenario, policy=first.policy, seeds=[s for p in parts for s in p.seeds], dt_s=first.dt_s,
        metrics=[m for p in parts for m in p.metrics],
        score_error_m=np.concatenate([p.score_error_m for p in parts]),
        errors=np.concatenate([p.errors for p in parts], axis=0), path=first.path,
    )
