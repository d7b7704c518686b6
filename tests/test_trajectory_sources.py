"""The random_circle and mixture trajectory sources (issue 17): config options of the existing
envs that give agents sustained tight turns. Same seed, same member; the draws fill their
ranges; members start at the origin and stay within the observation space; bad input names
its dotted field; a snapshot carries the members; rollouts do not depend on N or threads."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import auv_gym
from auv_gym import _core
from auv_gym.config import build_config, check_config
from auv_gym.envs.vector import TrackingVectorEnv

VEC = "vector_entry_point"
ENV_ID = "auv_gym/RandomTracking-v3"
CIRCLE: dict[str, Any] = {"source": "random_circle",
                          "family": {"radius_min_m": 1.0, "radius_max_m": 4.0, "speed_min_m_s": 0.5,
                                     "speed_max_m_s": 1.0}}
MIXTURE: dict[str, Any] = {"source": "mixture",
                           "members": [{"weight": 0.75, "spec": {"source": "random"}},
                                       {"weight": 0.25, "spec": CIRCLE}]}


def _members(trajectory: dict[str, Any], n: int, seed0: int = 0, **kw: Any) -> list[dict[str, Any]]:
    """The members that envs seeded ``seed0 + i`` draw at their first reset."""
    env = TrackingVectorEnv(n, trajectory=trajectory, num_threads=1, **kw)
    env.reset(seed=[seed0 + i for i in range(n)])
    out = [env._kernel.trajectory(i) for i in range(n)]
    env.close()
    return out


def test_the_sources_normalise_and_fill_the_circle_defaults() -> None:
    cfg = build_config(trajectory={"source": "random_circle"})
    assert cfg["trajectory"] == {"source": "random_circle",
                                 "family": {"radius_min_m": 1.0, "radius_max_m": 10.0, "speed_min_m_s": 0.4,
                                            "speed_max_m_s": 1.2}}
    cfg = build_config(trajectory=MIXTURE)
    first, second = cfg["trajectory"]["members"]
    assert first["weight"] == 0.75 and first["spec"]["family"] == auv_gym.config.default_family()
    assert second == {"weight": 0.25, "spec": CIRCLE}
    # a member may be a preset name, as the trajectory keyword may
    cfg = build_config(trajectory={"source": "mixture", "members": [{"weight": 1, "spec": "circle"}]})
    assert cfg["trajectory"]["members"][0]["spec"]["trajectory"]["kind"] == "circle"


@pytest.mark.parametrize("numerics", ["legacy", "portable"])
def test_same_seed_same_circle_bit_for_bit_and_each_in_its_ranges(numerics: str) -> None:
    a = _members(CIRCLE, 300, numerics=numerics)
    assert a == _members(CIRCLE, 300, numerics=numerics)
    assert a != _members(CIRCLE, 300, seed0=1000, numerics=numerics)
    fam = CIRCLE["family"]
    ccw = 0
    for c in a:
        assert c["kind"] == "circle"
        r, w = c["radius_m"], c["omega_rad_s"]
        assert fam["radius_min_m"] <= r <= fam["radius_max_m"]
        assert fam["speed_min_m_s"] * (1 - 1e-12) <= r * abs(w) <= fam["speed_max_m_s"] * (1 + 1e-12)
        assert 0.0 <= c["phase_rad"] < 2 * math.pi
        # p(0) = centre + R (cos phase, sin phase) = (0, 0)
        assert abs(c["cx_m"] + r * math.cos(c["phase_rad"])) < 1e-12
        assert abs(c["cy_m"] + r * math.sin(c["phase_rad"])) < 1e-12
        ccw += w > 0
    # binomial(300, 1/2): mean 150, standard deviation 8.7
    assert abs(ccw - 150) < 5 * 8.7, ccw
    radii = [c["radius_m"] for c in a]
    assert min(radii) < 1.1 and max(radii) > 3.9


def test_the_mixture_picks_members_by_weight() -> None:
    n = 4000
    kinds = [m["kind"] for m in _members(MIXTURE, n)]
    circles = kinds.count("circle")
    assert kinds.count("random_smooth") == n - circles
    # binomial(4000, 0.25): mean 1000, standard deviation 27.4
    sd = math.sqrt(n * 0.25 * 0.75)
    assert abs(circles - 1000) < 5 * sd, circles


@pytest.mark.parametrize("trajectory", [CIRCLE, MIXTURE], ids=["circle", "mixture"])
def test_the_reference_starts_at_the_origin(trajectory: dict[str, Any]) -> None:
    env = TrackingVectorEnv(50, **{**auv_gym.PRESETS[ENV_ID], "trajectory": trajectory})
    env.reset(seed=5)
    for i in range(50):
        ref = env._kernel.reference(i, 0.0)
        assert abs(ref[0]) < 1e-9 and abs(ref[1]) < 1e-9, (i, ref[:2])
    env.close()


def test_the_observation_space_has_the_new_bounds() -> None:
    _, derived = check_config(build_config(trajectory=CIRCLE, task_version=3))
    env = gym.make(ENV_ID, trajectory=CIRCLE)
    high = np.asarray(env.observation_space.high, dtype=np.float64)
    np.testing.assert_array_equal(high, np.asarray(derived["obs_bounds"], dtype=np.float32))
    # the reference's velocity, acceleration and jerk bounds: V, V^2/R, V^3/R^2 of the family
    names = list(auv_gym.OBS_NAMES)
    v, r = 1.0, 1.0
    for name, want in (("xd_dot_m_s", v), ("yd_ddot_m_s2", v * v / r), ("xd_dddot_m_s3", v**3 / r**2)):
        assert high[names.index(name)] == pytest.approx(want, rel=1e-5), name
    env.close()


@pytest.mark.parametrize("trajectory", [CIRCLE, MIXTURE], ids=["circle", "mixture"])
def test_rollouts_stay_in_the_observation_space(trajectory: dict[str, Any]) -> None:
    venv = gym.make_vec(ENV_ID, num_envs=16, vectorization_mode=VEC, trajectory=trajectory)
    obs, _ = venv.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(300):
        assert venv.observation_space.contains(obs)
        obs, *_ = venv.step(rng.uniform(-1, 1, (16, 2)).astype(np.float32))
    venv.close()
    env = gym.make(ENV_ID, trajectory=trajectory)
    o, _ = env.reset(seed=4)
    for _ in range(300):
        assert env.observation_space.contains(o)
        o, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            o, _ = env.reset()
    env.close()


@pytest.mark.parametrize("numerics", ["legacy", "portable"])
def test_the_rollout_does_not_depend_on_n_or_threads(numerics: str) -> None:
    def run(n: int, threads: int) -> np.ndarray:
        env = TrackingVectorEnv(n, num_threads=threads, trajectory=MIXTURE, numerics=numerics,
                                observation="integral", horizon_s=8.0)
        obs, _ = env.reset(seed=[40 + i for i in range(n)])
        rng = np.random.default_rng(8)
        rows = [obs[:3].copy()]
        for _ in range(200):  # past the horizon: the autoreset draws new members
            obs, *_ = env.step(rng.uniform(-1, 1, (131, 2)).astype(np.float32)[:n])
            rows.append(obs[:3].copy())
        env.close()
        return np.concatenate(rows)

    want = run(3, 1)
    assert np.array_equal(run(131, 1), want) and np.array_equal(run(131, 2), want)


def test_a_snapshot_carries_the_circle_members() -> None:
    env = auv_gym.TrackingEnv(trajectory=MIXTURE, horizon_s=5.0, task_version=3)
    # a seed whose first member is a circle
    seed = next(s for s in range(100) if (env.reset(seed=s), env.trajectory()["kind"])[1] == "circle")
    env.reset(seed=seed)
    for _ in range(20):
        env.step(np.array([0.3, -0.2], np.float32))
    snap = env._kernel.snapshot_json()
    twin = auv_gym.TrackingEnv(trajectory=MIXTURE, horizon_s=5.0, task_version=3)
    twin.reset(seed=seed + 1)
    twin._kernel.restore_json(snap)
    assert twin.trajectory() == env.trajectory() and env.trajectory()["kind"] == "circle"
    for _ in range(150):  # past the horizon
        a = np.array([0.2, 0.4], np.float32)
        o, r, term, trunc, _ = env.step(a)
        o2, r2, term2, trunc2, _ = twin.step(a)
        assert np.array_equal(o, o2) and r == r2 and (term, trunc) == (term2, trunc2)
        if term or trunc:
            assert np.array_equal(env.reset()[0], twin.reset()[0])
            assert twin.trajectory() == env.trajectory()


@pytest.mark.parametrize(
    ("trajectory", "exc", "message"),
    [
        ({"source": "random_circle", "family": {"radius_min_m": 0.0}}, ValueError,
         "invalid trajectory.family.radius_min_m = 0: must be finite and in (0, 10000]"),
        ({"source": "random_circle", "family": {"radius_min_m": 5.0, "radius_max_m": 2.0}}, ValueError,
         "invalid trajectory.family.radius_max_m = 2: must be finite and in [5, 10000]"),
        ({"source": "random_circle", "family": {"speed_max_m_s": 11.0}}, ValueError,
         "invalid trajectory.family.speed_max_m_s = 11: must be finite and in [0.4, 10]"),
        ({"source": "random_circle", "family": {"speed_min_m_s": math.nan}}, ValueError,
         "invalid trajectory.family.speed_min_m_s = nan: must be finite"),
        ({"source": "random_circle", "family": {"radius": 1.0}}, ValueError, "unknown field `radius`"),
        ({"source": "random_circle", "family": {"radius_min_m": "1"}}, TypeError,
         "trajectory.family.radius_min_m must be a real number"),
        ({"source": "random_circle", "radius_min_m": 1.0}, ValueError,
         "invalid trajectory.radius_min_m: a random_circle trajectory takes only 'family'"),
        ({"source": "mixture", "members": [{"weight": 1.0, "spec": CIRCLE}, {"weight": 0.0, "spec": CIRCLE}]},
         ValueError, "invalid trajectory.members[1].weight = 0: must be finite and in (0, 1000000]"),
        ({"source": "mixture", "members": [{"weight": math.inf, "spec": CIRCLE}]}, ValueError,
         "invalid trajectory.members[0].weight = inf: must be finite"),
        ({"source": "mixture", "members": [{"weight": 1.0, "spec": {"source": "random_circle",
                                                                    "family": {"speed_min_m_s": -1.0}}}]},
         ValueError, "invalid trajectory.members[0].spec.family.speed_min_m_s = -1: must be finite and in (0, 10]"),
        ({"source": "mixture", "members": [{"weight": 1.0, "spec": MIXTURE}]}, ValueError,
         "invalid trajectory.members[0].spec.source = mixture: must be 'fixed', 'random' or 'random_circle'"),
        ({"source": "mixture", "members": []}, ValueError,
         "invalid trajectory.members = (a list of 0 members): must hold 1 to 8 members"),
        ({"source": "mixture", "members": [{"weight": 1.0, "spec": CIRCLE}] * 9}, ValueError,
         "invalid trajectory.members = (a list of 9 members): must hold 1 to 8 members"),
        ({"source": "mixture", "members": CIRCLE}, TypeError, "trajectory.members must be a list"),
        ({"source": "mixture", "members": [{"spec": CIRCLE}]}, ValueError, "missing trajectory.members[0].weight"),
        ({"source": "mixture", "members": [{"weight": 1.0, "spec": CIRCLE, "p": 1}]}, ValueError,
         "invalid trajectory.members[0].p: a mixture member takes only 'weight' and 'spec'"),
        ({"source": "spiral"}, ValueError,
         "invalid trajectory.source = 'spiral': expected 'fixed', 'random', 'random_circle' or 'mixture'"),
    ],
)
def test_bad_input_names_the_dotted_field(trajectory: dict[str, Any], exc: type, message: str) -> None:
    with pytest.raises(exc) as e:
        gym.make(ENV_ID, trajectory=trajectory)
    assert message in str(e.value), str(e.value)


def test_the_kernel_refuses_bad_members_without_the_python_normalisation() -> None:
    # straight into Rust: the same dotted paths
    cfg = build_config(trajectory=MIXTURE)
    cfg["trajectory"]["members"][1]["weight"] = -2.0
    with pytest.raises(ValueError, match=r"^invalid trajectory\.members\[1\]\.weight = -2: must be finite and in"):
        _core.check_config(cfg)
    cfg["trajectory"]["members"][1] = {"weight": 1.0, "spec": {"source": "mixture", "members": []}}
    with pytest.raises(ValueError, match=r"^invalid trajectory\.members\[1\]\.spec\.source = mixture"):
        _core.Kernel(cfg, 2)
