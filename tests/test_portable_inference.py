"""The portable inference of learned agents (``auv_gym.benchmark.policies.portable_network``,
``auv_gym._core.Mlp``): SB3's deterministic action in double precision with a fixed order of
operations, so that suite v2's scores of the shipped agents are the same bits on every CPU.

That the bits do not depend on the instruction set is tested in Rust
(``policy::mlp::tests::every_instruction_set_gives_the_same_bits``) and that they do not depend
on the C maths library in ``tests/test_platform_independence.py``; here: that it is the agent
SB3 runs (to float32 rounding, with its saturation where SB3 saturates), that the suites route
agents through it, and the error paths.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import auv_gym  # noqa: F401
from auv_gym import agents
from auv_gym._core import Mlp
from auv_gym.benchmark import get_suite, load_policy, run_benchmark
from auv_gym.benchmark.policies import INFERENCE, PolicySpec, _Portable, _Predictor, portable_network


def _observations(d: int, n: int = 256, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (rng.standard_normal((n, d)) * 2.0).astype(np.float32)


@pytest.mark.parametrize("name", agents.names())
def test_every_shipped_agent_acts_as_its_sb3_predict_does_to_float32_rounding(name: str) -> None:
    spec = load_policy(name)
    portable, torch_ = spec.build({}, 0, "portable"), spec.build({}, 0, "torch")
    assert isinstance(portable, _Portable) and isinstance(torch_, _Predictor)
    assert portable.obs_dim == torch_.obs_dim
    obs = _observations(portable.obs_dim)
    start = np.zeros(len(obs), dtype=np.bool_)
    a, b = portable.act(obs, start), torch_.act(obs, start)
    assert a.dtype == np.float32 and a.shape == (len(obs), 2)
    # float32 rounding of a 128-wide sum, through tanh (SAC's squash adds its own)
    np.testing.assert_allclose(a, b, rtol=0, atol=5e-5)
    # the bounds are reached exactly where SB3 reaches them (its float32 clip and unscale)
    np.testing.assert_array_equal(np.abs(a) == 1.0, np.abs(b) == 1.0)
    assert 0 < np.mean(np.abs(a) == 1.0) < 1  # the observations exercise both cases
    # row by row: the same bits whatever the batch
    one = np.concatenate([portable.act(obs[i : i + 1], start[:1]) for i in range(0, len(obs), 37)])
    np.testing.assert_array_equal(one, a[::37])


def _tiny(algo: type, **kw: object) -> object:
    env = gym.make("auv_gym/Tracking-v0")
    if algo is not PPO:
        kw.setdefault("buffer_size", 1000)
    return algo("MlpPolicy", env, seed=0, device="cpu", **kw)


@pytest.mark.parametrize("algo", [PPO, SAC, TD3])
def test_an_untrained_model_of_each_covered_algorithm_matches_its_predict(algo: type) -> None:
    model = _tiny(algo, policy_kwargs={"net_arch": [32, 16]})
    net = portable_network(model)
    assert net is not None and net.obs_dim == 17
    obs = _observations(17, 64, seed=1)
    want, _ = model.predict(obs, deterministic=True)  # type: ignore[attr-defined]
    np.testing.assert_allclose(net.act(obs), want, rtol=0, atol=5e-5)


def test_vecnormalize_statistics_are_applied_as_sb3_applies_them() -> None:
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("auv_gym/Tracking-v0")]), clip_obs=3.0)
    rng = np.random.default_rng(2)
    venv.obs_rms.mean = rng.standard_normal(17)
    venv.obs_rms.var = rng.uniform(0.1, 4.0, 17)
    venv.training = False
    model = PPO("MlpPolicy", venv, seed=0, device="cpu")
    net = portable_network(model, venv)
    assert net is not None
    obs = _observations(17, 64, seed=3) * 3
    want, _ = model.predict(np.asarray(venv.normalize_obs(obs), dtype=np.float32), deterministic=True)
    np.testing.assert_allclose(net.act(obs), want, rtol=0, atol=5e-5)
    # without the statistics the actions are different: they were applied
    assert not np.allclose(portable_network(model).act(obs), want, atol=1e-3)  # type: ignore[union-attr]


def test_a_network_it_does_not_cover_falls_back_to_torch_with_a_warning(tmp_path) -> None:
    import torch

    model = _tiny(PPO, policy_kwargs={"activation_fn": torch.nn.ELU})
    assert portable_network(model) is None
    path = tmp_path / "elu.zip"
    model.save(str(path))  # type: ignore[attr-defined]
    spec = load_policy(str(path))
    with pytest.warns(RuntimeWarning, match="acts through torch"):
        built = spec.build({}, 0, "portable")
    assert isinstance(built, _Predictor)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert isinstance(spec.build({}, 0, "torch"), _Predictor)
    # through torch its rows are not independent: a Ray run keeps its scenarios whole
    assert not spec.rows_independent("portable") and not spec.rows_independent("torch")


def test_suite_v2_routes_agents_through_the_portable_inference_and_v1_through_torch() -> None:
    assert INFERENCE == ("portable", "torch")
    assert {s.agent_inference for s in get_suite("v2")} == {"portable"}
    assert {s.agent_inference for s in get_suite("v2-validation")} == {"portable"}
    assert {s.agent_inference for name in ("v0", "v1", "v0-validation", "v1-validation")
            for s in get_suite(name)} == {"torch"}
    seen: list[str] = []
    inner = load_policy("ppo_v3_seed0")

    def build(config: dict, seed: int, inference: str) -> object:
        seen.append(inference)
        return inner.build(config, seed, inference)

    spec = PolicySpec("probe", build, "sb3", inference_aware=True)
    v1 = run_benchmark([spec], suite="v1", scenarios=["paper_circle"], progress=False)
    v2 = run_benchmark([spec], suite="v2", scenarios=["paper_circle"], progress=False)
    assert seen == ["torch", "portable"]
    # the same agent to about 1e-4: both are SB3's action, rounded differently
    e1, e2 = v1.runs[("probe", "paper_circle")].errors, v2.runs[("probe", "paper_circle")].errors
    np.testing.assert_allclose(e2, e1, rtol=0, atol=1e-2)
    with pytest.raises(ValueError, match="inference: 'fast' is not one of"):
        spec.build({}, 0, "fast")


def test_an_old_two_argument_builder_still_works_and_ignores_the_inference() -> None:
    spec = PolicySpec("zero2", lambda c, s: load_policy("zero").build(c, s), "python")
    res = run_benchmark([spec], suite="v2", scenarios=["paper_line"], progress=False)
    assert ("zero2", "paper_line") in res.runs


def _layer(n_out: int, n_in: int, act: str = "identity") -> tuple[np.ndarray, np.ndarray, str]:
    return np.ones((n_out, n_in)), np.zeros(n_out), act


def test_bad_networks_and_observations_are_value_errors_naming_the_field() -> None:
    ok = Mlp([_layer(4, 3, "tanh"), _layer(2, 4)], "clip", (-1.0, -1.0), (1.0, 1.0))
    assert ok.obs_dim == 3 and ok.shape() == [(3, 4), (4, 2)]
    cases = [
        (([_layer(4, 3), _layer(2, 5)], "clip"), r"layers\[1\]\.weight"),
        (([_layer(3, 3)], "clip"), r"layers\[0\]\.bias"),
        (([(np.ones((2, 3)), np.zeros(3), "identity")], "clip"), r"layers\[0\]\.bias"),
        (([_layer(2, 3, "gelu")], "clip"), r"layers\[0\]\.activation"),
        (([_layer(2, 3)], "sigmoid"), "squash"),
        (([], "clip"), "layers"),
        (([(np.full((2, 3), np.nan), np.zeros(2), "identity")], "clip"), r"layers\[0\]\.weight\[0\]"),
    ]
    for (layers, squash), field in cases:
        with pytest.raises(ValueError, match=field):
            Mlp(layers, squash, (-1.0, -1.0), (1.0, 1.0))
    with pytest.raises(ValueError, match=r"low\[1\]"):
        Mlp([_layer(2, 3)], "clip", (-1.0, 1.0), (1.0, 1.0))
    with pytest.raises(ValueError, match=r"norm\.var\[2\]"):
        Mlp([_layer(2, 3)], "clip", (-1.0, -1.0), (1.0, 1.0), (np.zeros(3), np.array([1.0, 1.0, -1.0]), 0.0, 10.0))
    with pytest.raises(ValueError, match=r"norm\.mean"):
        Mlp([_layer(2, 3)], "clip", (-1.0, -1.0), (1.0, 1.0), (np.zeros(4), np.ones(4), 1e-8, 10.0))
    with pytest.raises(ValueError, match=r"obs has the wrong shape"):
        ok.act(np.zeros((2, 4), dtype=np.float32))
    with pytest.raises(ValueError, match=r"obs\[1\]\[2\]"):
        ok.act(np.array([[0, 0, 0], [0, 0, np.inf]], dtype=np.float32))
    with pytest.raises(ValueError, match="C-contiguous"):
        ok.act(np.zeros((3, 6), dtype=np.float32)[:, ::2])
    with pytest.raises(TypeError):
        ok.act(np.zeros((2, 3), dtype=np.float64))  # type: ignore[arg-type]
    assert ok.act(np.zeros((0, 3), dtype=np.float32)).shape == (0, 2)
    # 1e10 * +-1e300 overflows to +-inf, and inf - inf is NaN: an error, not a silent action
    spread = (np.array([[1e300], [-1e300]]), np.zeros(2), "identity")
    huge = Mlp([spread, (np.full((2, 2), 1e300), np.zeros(2), "identity")], "clip", (-1.0, -1.0), (1.0, 1.0))
    with pytest.raises(ValueError, match=r"action\[0\]\[0\]"):
        huge.act(np.array([[1e10]], dtype=np.float32))


def test_a_builder_loads_its_model_once_and_a_pickled_copy_loads_its_own() -> None:
    # every scenario's policy shares the loaded model and network; a copy sent to another
    # process (what the Ray backend does, with cloudpickle) carries neither and loads its own
    import pickle

    import cloudpickle

    spec = load_policy("ppo_v3_seed0")
    a, b = spec.build({}, 0), spec.build({}, 1)
    assert isinstance(a, _Portable) and isinstance(b, _Portable) and a._net is b._net
    blob = cloudpickle.dumps(spec)
    assert len(blob) < 20_000  # the archive is 0.5 MB
    copy = pickle.loads(blob)
    c = copy.build({}, 0)
    assert isinstance(c, _Portable) and c._net is not a._net
    obs = _observations(a.obs_dim, 64, seed=4)
    start = np.zeros(64, dtype=np.bool_)
    np.testing.assert_array_equal(c.act(obs, start), a.act(obs, start))
