"""The versioned standard suite of evaluation scenarios.

A scenario is a task configuration (reference, initial-state distribution, disturbance,
horizon, under the benchmark's default actuator limits and control period) plus fixed
evaluation seeds. Evaluation seeds start at 10 000; training and tuning use seeds below that
(``baselines/`` uses 0-9 999), so the evaluation episodes are never trained on.

Versions: ``v0`` runs its scenarios on the legacy numerics (``numerics = "legacy"``: the
platform's ``std`` functions for the random references, the random starts and the
randomisation, as task versions 0 and 1); ``v1`` (the default since issue 13) is the same
scenarios, seeds, limits and horizons on the portable numerics (``numerics = "portable"``, as
task version 2 and later: ``fastmath`` and the pure-Rust ``libm``), so that its results do not
depend on the C library. The two differ only in the last bits of those draws; scores move
accordingly (CHANGELOG). ``v2`` (the default since issue 16's follow-up) is ``v1``'s scenarios
with learned agents acting through the portable inference (``agent_inference = "portable"``:
:func:`~auv_gym.benchmark.policies.portable_network`, double precision in a fixed order, the
same bits on every CPU); under ``v0`` and ``v1`` they act through torch's float32 kernels
(``"torch"``), whose rounding depends on the CPU's instruction set, so a learned agent's ``v1``
scores are reproducible bit for bit only on a CPU like the one that recorded them (AVX-512).
The controllers' episodes are the same under ``v1`` and ``v2``.

Splits:

- ``paper``: the paper's three cases under the benchmark limits (deterministic: one episode).
- ``in_distribution``: the training distribution of ``auv_gym/RandomTracking-v0``, on evaluation
  seeds.
- ``heldout``: shapes that the random training family does not contain (circle, figure-eight,
  lawnmower) and disturbance levels beyond its training range (the paper's ``d_u = 0.7,
  d_r = 0.45`` and a stronger adverse one), plus faster random references.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from auv_gym.config import DISTURBANCE_PRESETS, INIT_PRESETS, TRAJECTORY_PRESETS, default_family

__all__ = ["DEFAULT_SUITE", "SUITES", "Scenario", "get_suite", "validation_of"]

EVAL_SEED_BASE = 10_000


@dataclass(frozen=True)
class Scenario:
    """One evaluation scenario."""

    name: str
    split: str
    env_kwargs: dict[str, Any]
    episodes: int
    seed_base: int
    #: metrics "after settling" use t >= settle_s
    settle_s: float = 10.0
    #: error band of the convergence time [m]
    eps_m: float = 0.1
    #: An episode succeeds when its max error after settling is at most this [m], it runs the
    #: full horizon and does not diverge.
    success_bound_m: float = 0.5
    description: str = ""
    tags: tuple[str, ...] = field(default_factory=tuple)
    #: ``"portable"`` or ``"torch"`` (:data:`auv_gym.benchmark.policies.INFERENCE`), how a
    #: learned agent's network is evaluated. Not part of ``to_dict()``; the suite's name says
    #: it.
    agent_inference: str = "portable"

    def seeds(self, episodes: int | None = None) -> list[int]:
        n = self.episodes if episodes is None else (1 if self.episodes == 1 else episodes)
        return [self.seed_base + j for j in range(n)]

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "split": self.split,
            "env_kwargs": self.env_kwargs,
            "episodes": self.episodes,
            "seeds": self.seeds(),
            "settle_s": self.settle_s,
            "eps_m": self.eps_m,
            "success_bound_m": self.success_bound_m,
            "description": self.description,
        }


def _suite_v0() -> list[Scenario]:
    calm = DISTURBANCE_PRESETS["none"]
    paper_d = DISTURBANCE_PRESETS["paper"]
    train_d = DISTURBANCE_PRESETS["random"]
    strong = {"kind": "constant", "d_u": -0.9, "d_v": 0.1, "d_r": -0.5}
    rnd = INIT_PRESETS["random"]
    paper_init = INIT_PRESETS["paper"]
    circle = {**TRAJECTORY_PRESETS["circle"], "radius_m": 10.0, "omega_rad_s": 0.08}
    fast = {**default_family(), "speed_min_m_s": 1.2, "speed_max_m_s": 1.6}
    specs: list[tuple[str, str, dict[str, Any], int, str]] = [
        ("paper_line", "paper", {"trajectory": "paper_line", "init": paper_init, "disturbance": calm,
                                 "horizon_s": 20.0}, 1, "paper case 1"),
        ("paper_circle", "paper", {"trajectory": "paper_circle", "init": paper_init, "disturbance": calm,
                                   "horizon_s": 20.0}, 1, "paper case 2"),
        ("paper_line_disturbed", "paper", {"trajectory": "paper_line", "init": paper_init,
                                           "disturbance": paper_d, "horizon_s": 20.0}, 1, "paper case 3"),
        ("random_calm", "in_distribution", {"trajectory": "random", "init": rnd, "disturbance": calm,
                                            "horizon_s": 30.0}, 32, "training references, calm"),
        ("random_disturbed", "in_distribution", {"trajectory": "random", "init": rnd, "disturbance": train_d,
                                                 "horizon_s": 30.0}, 32, "training distribution"),
        ("circle_calm", "heldout", {"trajectory": circle, "init": rnd, "disturbance": calm, "horizon_s": 30.0},
         16, "circle R 10 m at 0.8 m/s"),
        ("circle_disturbed", "heldout", {"trajectory": circle, "init": rnd, "disturbance": paper_d,
                                         "horizon_s": 30.0}, 16, "circle R 10 m, paper disturbance"),
        ("lemniscate_calm", "heldout", {"trajectory": "lemniscate", "init": rnd, "disturbance": calm,
                                        "horizon_s": 30.0}, 16, "figure-eight 20 m x 8 m"),
        ("lemniscate_disturbed", "heldout", {"trajectory": "lemniscate", "init": rnd, "disturbance": paper_d,
                                             "horizon_s": 30.0}, 16, "figure-eight, paper disturbance"),
        ("lawnmower_calm", "heldout", {"trajectory": "lawnmower", "init": rnd, "disturbance": calm,
                                       "horizon_s": 40.0}, 16, "survey legs 20 m, 6 m apart"),
        ("lawnmower_disturbed", "heldout", {"trajectory": "lawnmower", "init": rnd, "disturbance": paper_d,
                                            "horizon_s": 40.0}, 16, "survey, paper disturbance"),
        ("random_fast", "heldout", {"trajectory": {"source": "random", "family": fast}, "init": rnd,
                                    "disturbance": train_d, "horizon_s": 30.0}, 32,
         "random references at 1.2-1.6 m/s"),
        ("random_strong_disturbance", "heldout", {"trajectory": "random", "init": rnd, "disturbance": strong,
                                                  "horizon_s": 30.0}, 32, "adverse d_u -0.9, d_v 0.1, d_r -0.5"),
    ]
    out = []
    for k, (name, split, kwargs, episodes, desc) in enumerate(specs):
        out.append(Scenario(name=name, split=split, env_kwargs=kwargs, episodes=episodes,
                            seed_base=EVAL_SEED_BASE + 1000 * k, description=desc, agent_inference="torch"))
    return out


def _suite_v1() -> list[Scenario]:
    """Suite v1: suite v0's scenarios on the portable numerics (``numerics = "portable"``)."""
    return [replace(s, env_kwargs={**s.env_kwargs, "numerics": "portable"}) for s in _suite_v0()]


def _suite_v2() -> list[Scenario]:
    """Suite v2: suite v1's scenarios with learned agents on the portable inference."""
    return [replace(s, agent_inference="portable") for s in _suite_v1()]


#: First validation seed: scenario ``k`` of a validation suite starts at
#: ``VALIDATION_SEED_BASE + VALIDATION_SEED_STRIDE k`` (all below :data:`EVAL_SEED_BASE`).
VALIDATION_SEED_BASE = 6_000
VALIDATION_SEED_STRIDE = 300


def validation_of(scenarios: list[Scenario], episodes: int = 8) -> list[Scenario]:
    """The same scenarios on validation seeds (below :data:`EVAL_SEED_BASE`, so never an
    evaluation episode), with at most ``episodes`` each: what training runs evaluate and
    design choices are made on; the evaluation suite runs once per final agent."""
    out = [replace(s, seed_base=VALIDATION_SEED_BASE + VALIDATION_SEED_STRIDE * k, episodes=min(s.episodes, episodes))
           for k, s in enumerate(scenarios)]
    return out


#: The registered suites, by name. ``v2`` is the evaluation suite on the portable numerics
#: and the portable agent inference, ``v1`` the same with agents on torch (what results
#: before it used), ``v0`` that on the legacy numerics (before issue 13), and
#: ``v*-validation`` their scenarios on validation seeds (``validation_of``).
SUITES: dict[str, list[Scenario]] = {"v0": _suite_v0(), "v1": _suite_v1(), "v2": _suite_v2()}
SUITES["v0-validation"] = validation_of(SUITES["v0"])
SUITES["v1-validation"] = validation_of(SUITES["v1"])
SUITES["v2-validation"] = validation_of(SUITES["v2"])

#: The suite ``auv-gym bench``, :func:`~auv_gym.benchmark.run_benchmark` and the robustness
#: study use unless told otherwise.
DEFAULT_SUITE = "v2"


def get_suite(name: str = DEFAULT_SUITE, scenarios: list[str] | None = None) -> list[Scenario]:
    """The scenarios of suite ``name``, optionally only those named in ``scenarios``."""
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; available: {sorted(SUITES)}")
    suite = SUITES[name]
    if scenarios is None:
        return list(suite)
    known = {s.name: s for s in suite}
    unknown = [s for s in scenarios if s not in known]
    if unknown:
        raise ValueError(f"unknown scenarios {unknown} in suite {name!r}; available: {sorted(known)}")
    return [known[s] for s in scenarios]
