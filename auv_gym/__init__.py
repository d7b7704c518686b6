"""auv-gym: a reinforcement-learning benchmark for trajectory tracking of an underactuated AUV.

``import auv_gym`` registers the environments with Gymnasium:

- ``auv_gym/Tracking-v0``: the configurable task (default: 5 m circle at 0.75 m/s);
- ``auv_gym/PaperLine-v0``, ``auv_gym/PaperCircle-v0``, ``auv_gym/PaperLineDisturbed-v0``:
  the paper's three cases (Wang & Du 2024) under the benchmark's actuator limits;
- ``auv_gym/RandomTracking-v0``: the training distribution (random smooth references, random
  starts, random constant disturbances);
- ``auv_gym/RandomTrackingDR-v0``: RandomTracking-v0 under domain randomisation (the ``"dr"``
  preset of :mod:`auv_gym.randomization`: disturbance processes, ocean current, measurement
  noise, actuator lag and delay, plant-parameter mismatch);
- ``-v1`` of each: the same task with the extended observation (27 components: the reference in
  the body frame) and the reward's heading term on the hull's heading instead of the course
  (learned agents no longer spin; see baselines/README.md);
- ``-v2`` of each: the ``-v1`` task with platform-independent, vectorised numerics for the
  random reference, the random start and the randomisation (``numerics="portable"``: the same
  bits on every platform; faster random references);
- ``-v3`` of each: the ``-v2`` task with the integral observation (31 components: the integral
  of the body-frame error and the previous error appended, :data:`auv_gym.INT_NAMES`), for policies
  that remove a steady offset;
- ``auv_gym/RandomTrackingDR-v4``: RandomTrackingDR-v3 with the randomisation's within-episode
  variates from counter-based random streams (``streams="counter"``), drawn for many envs at
  once (faster; the same distributions, other draws). The other tasks draw nothing within an
  episode, so their ``-v3`` ids are already version 4's task bit for bit;
- ``auv_gym/RandomTrackingDR-v5``: RandomTrackingDR-v4 with the randomisation's within-episode
  normals computed in single precision from the same random words (``normals="single"``:
  cheaper; version 4's normals to within 1e-6, the same episode settings, other results). Only the DR task has a
  ``-v5``, as only it has a ``-v4``.

The benchmark suite is the same for every version; each policy reads the observation width
it was trained on.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from auv_gym import _core
from auv_gym.config import build_config, check_config, default_config, merge_config
from auv_gym.controllers import NFTSM, NTSMC
from auv_gym.envs.tracking import EXT_NAMES, INFO_NAMES, INT_NAMES, OBS_NAMES, TrackingEnv

__version__: str = _core.__version__

__all__ = [
    "ENV_IDS",
    "EXT_NAMES",
    "INFO_NAMES",
    "INT_NAMES",
    "NFTSM",
    "NTSMC",
    "OBS_NAMES",
    "PRESETS",
    "TrackingEnv",
    "__version__",
    "build_config",
    "default_config",
]

#: Keyword arguments of each registered id.
PRESETS: dict[str, dict[str, Any]] = {
    "auv_gym/Tracking-v0": {},
    "auv_gym/PaperLine-v0": {"trajectory": "paper_line", "init": "paper", "disturbance": "none", "horizon_s": 20.0},
    "auv_gym/PaperCircle-v0": {"trajectory": "paper_circle", "init": "paper", "disturbance": "none",
                               "horizon_s": 20.0},
    "auv_gym/PaperLineDisturbed-v0": {"trajectory": "paper_line", "init": "paper", "disturbance": "paper",
                                      "horizon_s": 20.0},
    "auv_gym/RandomTracking-v0": {"trajectory": "random", "init": "random", "disturbance": "random",
                                  "horizon_s": 30.0},
    "auv_gym/RandomTrackingDR-v0": {"trajectory": "random", "init": "random", "disturbance": "random",
                                    "horizon_s": 30.0, "randomization": "dr"},
}

# The -v1 ids: the same tasks at task version 1 (auv_gym.config.TASK_VERSIONS: the extended
# observation and the reward's heading term on the hull's heading).
# The -v2 ids: task version 2 (version 1 with the portable, vectorised numerics).
# The -v3 ids: task version 3 (version 2 with the integral observation).
for _id, _kw in list(PRESETS.items()):
    for _v in (1, 2, 3):
        PRESETS[_id.replace("-v0", f"-v{_v}")] = {**_kw, "task_version": _v}
# The -v4 id: task version 4 (version 3 with the counter-based random streams), and the -v5
# id: task version 5 (version 4 with the single-precision normals), for the one task whose
# randomisation draws within episodes.
PRESETS["auv_gym/RandomTrackingDR-v4"] = {**PRESETS["auv_gym/RandomTrackingDR-v0"], "task_version": 4}
PRESETS["auv_gym/RandomTrackingDR-v5"] = {**PRESETS["auv_gym/RandomTrackingDR-v0"], "task_version": 5}

ENV_IDS: tuple[str, ...] = tuple(PRESETS)


def _default_steps(kwargs: dict[str, Any]) -> int:
    """The episode length in steps of a preset: ``round(horizon_s / dt_s)``, as the kernel
    derives it."""
    steps: int = check_config(merge_config(**kwargs))[1]["max_steps"]
    return steps


def _register() -> None:
    # max_episode_steps is the preset's horizon, so that TimeLimit and the wrappers that read
    # spec.max_episode_steps (TimeAwareObservation) see the episode length. The kwargs carry
    # max_episode_steps=None so that make_vec does not pass the registered value to the vector
    # entry point as if the caller had given it: an explicit max_episode_steps sets the
    # episode length (TrackingEnv._match_time_limit, envs._batch.with_step_limit).
    for env_id, kwargs in PRESETS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="auv_gym.envs.tracking:TrackingEnv",
            vector_entry_point="auv_gym.envs.vector:TrackingVectorEnv",
            max_episode_steps=_default_steps(kwargs),
            kwargs={**kwargs, "max_episode_steps": None},
            disable_env_checker=False,
        )


_register()
