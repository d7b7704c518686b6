"""One name table for the output layout (issue 13, item 4): :mod:`auv_gym._layout`.

Every path reports the same info keys (the single env, the native vector env with and without
``copy``, the SB3 adapter, the benchmark runner's per-step columns), in the same order, with the
same values for the same seed and actions.
"""

from __future__ import annotations

import types
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import auv_gym
from auv_gym import _core, _layout
from auv_gym.benchmark import runner
from auv_gym.benchmark.policies import from_object
from auv_gym.benchmark.suite import Scenario

KW: dict[str, Any] = {"trajectory": "circle", "disturbance": "paper", "init": "random", "horizon_s": 3.0}
SEED = 11
ACTION = np.array([0.4, -0.3], dtype=np.float32)


def single_env_infos(steps: int) -> list[dict[str, Any]]:
    env = gym.make("auv_gym/Tracking-v0", **KW)
    _, info = env.reset(seed=SEED)
    out = [info]
    for _ in range(steps):
        _, _, term, trunc, info = env.step(ACTION)
        out.append(info)
        if term or trunc:
            break
    env.close()
    return out


def test_the_table_is_the_kernels() -> None:
    assert _layout.INFO_NAMES == tuple(_core.INFO_NAMES)
    assert _layout.FLAG_NAMES == tuple(_core.FLAG_NAMES)
    assert _layout.INFO_KEYS == (*_core.INFO_NAMES, *(f for f in _core.FLAG_NAMES if f not in _layout.STEP_FLAGS))
    assert auv_gym.INFO_NAMES == _layout.INFO_NAMES and auv_gym.OBS_NAMES == _layout.OBS_NAMES
    assert _core.INFO_NAMES[_layout.POS_ERROR] == "pos_error"
    assert _core.FLAG_NAMES[_layout.TRUNCATED] == "truncated"
    with pytest.raises(KeyError, match="not an info column"):
        _layout.info_index("diverged")
    with pytest.raises(KeyError, match="not a flag column"):
        _layout.flag_index("tau_u")


def test_the_single_env_reports_the_table() -> None:
    for info in single_env_infos(3):
        assert tuple(info) == _layout.INFO_KEYS


@pytest.mark.parametrize("copy", [True, False])
def test_the_native_vector_env_reports_the_single_envs_keys_and_values(copy: bool) -> None:
    ref = single_env_infos(5)
    venv = gym.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode="vector_entry_point", copy=copy, **KW)
    _, infos = venv.reset(seed=SEED)
    got = [infos]
    for _ in range(len(ref) - 1):
        *_, infos = venv.step(np.tile(ACTION, (2, 1)))
        got.append({k: np.array(v, copy=True) for k, v in infos.items()})
    venv.close()
    for r, g in zip(ref, got, strict=True):
        assert [k for k in g if not k.startswith("_")] == list(_layout.INFO_KEYS)
        assert [k for k in g if k.startswith("_")] == [f"_{k}" for k in _layout.INFO_KEYS]
        assert {k: g[k][0].item() for k in _layout.INFO_KEYS} == r


def test_the_sb3_adapter_reports_the_single_envs_keys_and_values() -> None:
    pytest.importorskip("stable_baselines3")
    from auv_gym.wrappers.sb3 import make_sb3_vec_env

    ref = single_env_infos(5)
    venv = make_sb3_vec_env("auv_gym/Tracking-v0", num_envs=2, seed=SEED, **KW)
    venv.reset()
    for r in ref[1:]:
        _, _, dones, infos = venv.step(np.tile(ACTION, (2, 1)))
        assert not dones[0]
        assert {k: infos[0][k] for k in _layout.INFO_KEYS} == r
        assert set(infos[0]) - set(_layout.INFO_KEYS) <= {"episode", "terminal_observation", "TimeLimit.truncated"}
    venv.close()


class _Recorder:
    """Wraps a kernel: after each ``step_cols``, the first env's info by the layout's names."""

    def __init__(self, kernel: Any, seen: list[dict[str, Any]]) -> None:
        self._k, self._seen = kernel, seen

    def __getattr__(self, name: str) -> Any:
        return getattr(self._k, name)

    def step_cols(self, actions: Any, obs: Any, rew: Any, flags: Any, info: Any, *rest: Any) -> None:
        self._k.step_cols(actions, obs, rew, flags, info, *rest)
        self._seen.append({k: (flags if f else info)[row, 0].item() for k, f, row in _layout.info_sources()})


def test_the_benchmark_runner_reads_the_same_columns(monkeypatch: pytest.MonkeyPatch) -> None:
    ref = single_env_infos(10_000)  # the whole episode
    seen: list[dict[str, Any]] = []
    fake = types.SimpleNamespace(**{k: getattr(_core, k) for k in dir(_core) if not k.startswith("__")})
    fake.Kernel = lambda *a, **kw: _Recorder(_core.Kernel(*a, **kw), seen)
    monkeypatch.setattr(runner, "_core", fake)
    scn = Scenario(name="layout", split="test", env_kwargs=KW, episodes=1, seed_base=SEED, settle_s=1.0)
    run = runner.run_scenario(scn, from_object(lambda obs: np.tile(ACTION, (len(obs), 1))))
    assert seen == ref[1:]
    # what the runner keeps of them: the error column, the saturation and the end flags
    np.testing.assert_array_equal(run.errors[0, : len(ref)], [i["pos_error"] for i in ref])
    m = run.metrics[0]
    assert (m.diverged, m.lost_track) == (ref[-1]["diverged"], ref[-1]["lost_track"])


def test_the_info_dict_builder_lays_out_values_then_masks() -> None:
    build = _layout.info_dict_builder(range(len(_layout.INFO_KEYS)))
    d = build([f"v{i}" for i in range(len(_layout.INFO_KEYS))], "m")
    assert list(d.items())[:4] == [("tau_u", "v0"), ("_tau_u", "m"), ("tau_r", "v1"), ("_tau_r", "m")]
    assert len(d) == 2 * len(_layout.INFO_KEYS)
    with pytest.raises(ValueError, match="positions must be"):
        _layout.info_dict_builder([0, 1])
