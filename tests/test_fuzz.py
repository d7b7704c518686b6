"""Property-based fuzzing (Hypothesis) of everything a user hands the envs: keyword arguments,
randomisation specs, actions, observations given to the controllers and snapshots.

Properties: bad input raises ``ValueError`` or ``TypeError`` and nothing else (no
``OverflowError``, ``KeyError``, ``RecursionError``, never a Rust ``PanicException``); input that
is accepted steps with finite observations and rewards inside their spaces.

Deterministic and bounded for CI: ``derandomize=True`` (the same examples on every run, no
example database), ``max_examples`` per test so that the file runs in well under a minute.
``AUV_GYM_FUZZ_SCALE=20`` multiplies the example counts for a longer local run.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import auv_gym
from auv_gym.config import DISTURBANCE_PRESETS, INIT_PRESETS, PARAMS_PRESETS, TRAJECTORY_DEFAULTS, TRAJECTORY_PRESETS
from auv_gym.randomization import PRESETS as RZ_PRESETS

SCALE = float(os.environ.get("AUV_GYM_FUZZ_SCALE", "1"))


def fuzz(n: int) -> settings:
    return settings(max_examples=max(1, round(n * SCALE)), deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])


ALLOWED = (ValueError, TypeError)


def only_value_or_type_errors(f: Any, *args: Any, **kwargs: Any) -> tuple[Any, BaseException | None]:
    """``f(*args, **kwargs)``, or the ValueError/TypeError it raised; any other exception
    (a ``PanicException`` is a ``BaseException``) fails the property."""
    try:
        out = f(*args, **kwargs)
    except ALLOWED as e:
        assert str(e), f"{type(e).__name__} without a message"
        event(f"rejected: {type(e).__name__}")
        return None, e
    except BaseException as e:  # the property: nothing else escapes
        if isinstance(e, KeyboardInterrupt):
            raise
        raise AssertionError(f"{type(e).__module__}.{type(e).__name__} escaped: {e!s:.300}") from e
    event("accepted")
    return out, None


# --- values --------------------------------------------------------------------------------

HOSTILE_NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, -1, 1e-300, -1e-300, 1e300, 10**400, -(10**400), 2**32, 2**32 - 1, 2**64, 5e-324]),
    st.floats(width=32, allow_nan=True).map(np.float32),
    st.integers(-(2**31), 2**31 - 1).map(np.int64),
)
JUNK = st.one_of(
    st.none(), st.booleans(), st.text(max_size=6), st.just([]), st.just({}), st.just(np.bool_(True)),
    st.complex_numbers(max_magnitude=10, allow_nan=False), st.just(b"x"), st.just(object()),
)
LEAF = st.one_of(HOSTILE_NUMBERS, JUNK, st.lists(HOSTILE_NUMBERS, max_size=3))


def _nested(depth: int) -> dict[str, Any]:
    d: dict[str, Any] = {}
    for _ in range(depth):
        d = {"accel": d}
    return d



_FAMILY = ("speed_min_m_s", "speed_max_m_s", "accel_max_m_s2", "curvature_max_1_m", "period_min_s", "period_max_s",
           "intensity_min")
_DIST_KINDS = ["none", "constant", "uniform_constant", "piecewise_constant", "sinusoidal", "gauss_markov", "gust"]
_NOISE = ("pos_std_m", "heading_std_rad", "vel_std_m_s", "yaw_rate_std_rad_s")
_REWARD = ("w_track", "w_heading", "w_effort", "w_smooth", "track_scale_m")


def kwarg_strategies(hostile: bool) -> tuple[st.SearchStrategy[Any], st.SearchStrategy[Any]]:
    """Strategies for the env keyword arguments and for ``randomization=`` specs: plausible
    values (still often out of range) with, when ``hostile``, anything else mixed in at every
    level."""
    junk = LEAF if hostile else st.nothing()
    junk_list = st.lists(HOSTILE_NUMBERS, max_size=3) if hostile else st.nothing()

    def number(lo: float, hi: float) -> st.SearchStrategy[Any]:
        return st.one_of(st.floats(lo, hi), st.floats(lo, hi), st.floats(lo, hi), junk)

    def pair(lo: float, hi: float) -> st.SearchStrategy[Any]:
        plausible = st.tuples(st.floats(lo, hi), st.floats(lo, hi)).map(sorted)
        return st.one_of(plausible, plausible, junk_list, junk)

    def count(lo: int, hi: int) -> st.SearchStrategy[Any]:
        return st.one_of(st.integers(lo, hi), junk)

    def some_of(fields: dict[str, st.SearchStrategy[Any]], **required: Any) -> st.SearchStrategy[Any]:
        return st.fixed_dictionaries(required, optional=fields)

    def names(*choices: str, bad: tuple[str, ...] | list[str] = ()) -> st.SearchStrategy[Any]:
        """One of ``choices``; when hostile, sometimes one of the ``bad`` names or junk."""
        wrong = [st.sampled_from(list(bad))] if hostile and bad else []
        return st.one_of(st.sampled_from(choices), *wrong, junk)

    traj_fields = {f: number(-20.0, 20.0) for d in TRAJECTORY_DEFAULTS.values() for f in d}
    traj_fields.update(num_legs=count(0, 12), first_turn_left=st.one_of(st.booleans(), junk),
                       radius_m=number(0.1, 20.0))
    if hostile:
        traj_fields["bogus"] = junk
    family = some_of({**{f: number(0.0, 100.0) for f in _FAMILY}, "num_harmonics": count(0, 12)})
    trajectory = st.one_of(
        names(*TRAJECTORY_PRESETS, "random", bad=["spiral"]),
        some_of(traj_fields, kind=names(*TRAJECTORY_DEFAULTS, bad=["random_smooth", "none"])),
        some_of({"family": family}, source=names("random", bad=["other"])),
        some_of({"trajectory": names(*TRAJECTORY_PRESETS)}, source=st.just("fixed")),
        junk,
    )

    dist_fields = {f: st.one_of(number(-2.0, 2.0), pair(-2.0, 2.0)) for f in ("d_u", "d_v", "d_r")}
    process_fields = {
        **dist_fields, "sigma_u": number(0.0, 1.0), "sigma_v": number(0.0, 1.0), "sigma_r": number(0.0, 1.0),
        "tau_s": number(0.0, 100.0), "mean_dwell_s": number(0.0, 100.0), "freq_hz": pair(0.0, 20.0),
        "amp_u": pair(0.0, 1.0), "amp_v": pair(0.0, 1.0), "amp_r": pair(0.0, 1.0), "mean_u": number(-1.0, 1.0),
    }
    disturbance = st.one_of(names(*DISTURBANCE_PRESETS, bad=["hurricane"]),
                            some_of(dist_fields, kind=st.sampled_from(_DIST_KINDS[:3])),
                            some_of(process_fields, kind=names(*_DIST_KINDS[:-1], bad=["gust"])), junk)
    init_fields = {f: number(-3.0, 3.0) for d in INIT_PRESETS.values() for f in d if f != "kind"}
    init = st.one_of(names(*INIT_PRESETS, bad=["anywhere"]),
                     some_of(init_fields, kind=names("fixed", "random", bad=["teleport"])), some_of(init_fields),
                     junk)
    params = st.one_of(names(*PARAMS_PRESETS, bad=["heavy"]),
                       some_of({k: st.one_of(st.floats(min(0.5 * v, 1.5 * v), max(0.5 * v, 1.5 * v)), junk)
                                for k, v in PARAMS_PRESETS["paper"].items()}), junk)
    heading = names("course", "body", bad=["stern"])
    reward = st.one_of(some_of({**{k: number(0.0, 5.0) for k in _REWARD}, "heading": heading}), junk)
    envelope = st.one_of(some_of({k: number(0.0, 20.0) for k in ("u_max_m_s", "v_max_m_s", "r_max_rad_s")}), junk)

    current = some_of({"speed_m_s": st.one_of(number(0.0, 1.0), pair(0.0, 1.0)),
                       "direction_rad": st.one_of(number(-4.0, 4.0), pair(-4.0, 4.0)),
                       "speed_sigma_m_s": number(0.0, 0.2), "speed_tau_s": number(0.0, 100.0),
                       "direction_sigma_rad": number(0.0, 0.5), "direction_tau_s": number(0.0, 100.0)},
                      kind=names("none", "constant", "random", bad=["tide"]))
    scale = some_of({"scale": number(0.0, 2.0), "lo": number(0.0, 2.0), "hi": number(0.0, 2.0),
                     "std": number(0.0, 1.0), "clip": number(0.0, 3.0)},
                    kind=names("fixed", "uniform", "normal", bad=["lognormal"]))
    rz_fields = {
        "accel": st.one_of(some_of(process_fields, kind=names(*_DIST_KINDS[:-1], bad=["gust"])), junk),
        "current": st.one_of(current, junk),
        "obs_noise": st.one_of(some_of({k: number(0.0, 0.5) for k in _NOISE}), junk),
        "actuator": st.one_of(some_of({"lag_tau_s": number(0.0, 1.0), "delay_steps": count(-hostile, 20)}), junk),
        "params": st.one_of(some_of({k: st.one_of(scale, junk) for k in PARAMS_PRESETS["paper"]}), junk),
        "context": names("off", "info", "observation", bad=["sideways"]),
    }
    if hostile:
        rz_fields["noise"] = junk
    randomization = st.one_of(some_of(rz_fields), names(*RZ_PRESETS, bad=["wild", "missing.toml", "x.yaml"]),
                              *([st.sampled_from([17, 40]).map(_nested), junk] if hostile else []))

    kwargs = {
        "trajectory": trajectory, "disturbance": disturbance, "init": init, "params": params, "reward": reward,
        "envelope": envelope, "randomization": randomization, "observation": names("base", "extended", bad=["wide"]),
        "task_version": count(-hostile, 1 + hostile), "tau_u_max_n": number(0.0, 200.0),
        "tau_r_max_nm": number(0.0, 200.0), "dt_s": number(0.0 if hostile else 0.01, 1.0),
        "substeps": count(1 - hostile, 20), "horizon_s": number(0.0 if hostile else 1.0, 3.0),
        "lost_track_m": number(0.0 if hostile else 2.0, 20.0),
    }
    if hostile:
        kwargs["bogus_kwarg"] = junk
    return some_of(kwargs), randomization


KWARGS, RANDOMIZATION = kwarg_strategies(hostile=True)
PLAUSIBLE_KWARGS, PLAUSIBLE_RANDOMIZATION = kwarg_strategies(hostile=False)


def _check_steps(env: gym.Env, steps: int, seed: int) -> None:
    obs, _ = env.reset(seed=seed)
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    env.action_space.seed(seed)
    for _ in range(steps):
        obs, reward, term, trunc, _ = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        assert math.isfinite(reward)
        if term or trunc:
            obs, _ = env.reset()
            assert np.all(np.isfinite(obs))


@fuzz(500)
@given(kwargs=st.one_of(KWARGS, PLAUSIBLE_KWARGS))
def test_fuzzed_kwargs_raise_only_value_or_type_errors_and_accepted_ones_step_finitely(kwargs: dict) -> None:
    env, err = only_value_or_type_errors(auv_gym.TrackingEnv, **kwargs)
    if err is None:
        only_value_or_type_errors(_check_steps, env, 8, 0)
        # a ValueError/TypeError from a config the constructor accepted is a bug too
        _check_steps(env, 8, 1)


@fuzz(80)
@given(kwargs=st.one_of(KWARGS, PLAUSIBLE_KWARGS), n=st.integers(1, 5))
def test_fuzzed_kwargs_through_the_vector_env(kwargs: dict, n: int) -> None:
    env, err = only_value_or_type_errors(gym.make_vec, "auv_gym/Tracking-v0", num_envs=n,
                                         vectorization_mode="vector_entry_point", **kwargs)
    if err is None:
        obs, _ = env.reset(seed=0)
        for _ in range(4):
            obs, rew, _, _, _ = env.step(env.action_space.sample())
            assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))
        env.close()


@fuzz(300)
@given(spec=st.one_of(RANDOMIZATION, PLAUSIBLE_RANDOMIZATION))
def test_fuzzed_randomization_specs(spec: Any) -> None:
    env, err = only_value_or_type_errors(gym.make, "auv_gym/RandomTracking-v1", randomization=spec, horizon_s=1.0)
    if err is None:
        _check_steps(env, 6, 0)


# --- actions and observations --------------------------------------------------------------

_DTYPES = st.sampled_from([np.float32, np.float64, np.float16, np.int64, np.int8, np.uint8, np.bool_, np.complex64,
                           np.str_, np.object_])


def _elements(dtype: Any) -> st.SearchStrategy[Any] | None:
    if np.dtype(dtype).kind == "f":
        return st.floats(allow_nan=True, allow_infinity=True, width=8 * min(np.dtype(dtype).itemsize, 8))
    if np.dtype(dtype).kind == "O":
        return st.one_of(st.none(), st.floats(-2, 2), st.text(max_size=2))
    return None


ARRAYS = _DTYPES.flatmap(lambda dt: hnp.arrays(dt, hnp.array_shapes(min_dims=0, max_dims=3, max_side=4),
                                               elements=_elements(dt)))
ACTIONS = st.one_of(
    ARRAYS,
    hnp.arrays(np.float64, 2, elements=st.floats(allow_nan=True, allow_infinity=True)),
    hnp.arrays(np.float32, 2, elements=st.floats(width=32, allow_nan=False, allow_infinity=False)),
    st.lists(st.one_of(HOSTILE_NUMBERS, JUNK), max_size=3),
    LEAF,
)


@pytest.fixture(scope="module")
def single() -> auv_gym.TrackingEnv:
    return auv_gym.TrackingEnv(horizon_s=1e4)


@fuzz(300)
@given(action=ACTIONS)
def test_fuzzed_actions_on_the_single_env(single: auv_gym.TrackingEnv, action: Any) -> None:
    single.reset(seed=0)
    before = single.state.copy()
    out, err = only_value_or_type_errors(single.step, action)
    if err is None:
        obs, reward, _, _, _ = out
        assert np.all(np.isfinite(obs)) and math.isfinite(reward) and single.observation_space.contains(obs)
    else:
        np.testing.assert_array_equal(single.state, before)  # a rejected action changes nothing


@pytest.fixture(scope="module")
def vec() -> Any:
    v = gym.make_vec("auv_gym/RandomTrackingDR-v1", num_envs=3, vectorization_mode="vector_entry_point")
    yield v
    v.close()


VEC_ACTIONS = st.one_of(ACTIONS, hnp.arrays(st.sampled_from([np.float32, np.float64]), (3, 2),
                                            elements=st.floats(allow_nan=True, allow_infinity=True, width=32)))


@fuzz(200)
@given(action=VEC_ACTIONS)
def test_fuzzed_actions_on_the_vector_env(vec: Any, action: Any) -> None:
    vec.reset(seed=0)
    out, err = only_value_or_type_errors(vec.step, action)
    if err is None:
        obs, rew, _, _, _ = out
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))


OBSERVATIONS = st.one_of(ARRAYS, hnp.arrays(np.float32, st.sampled_from([(17,), (2, 17), (27,), (1, 17)]),
                                            elements=st.floats(allow_nan=True, allow_infinity=True, width=32)),
                         LEAF)


@fuzz(200)
@given(obs=OBSERVATIONS)
def test_fuzzed_observations_given_to_the_controllers(obs: Any) -> None:
    for ctrl in (auv_gym.NFTSM(), auv_gym.NTSMC()):
        out, err = only_value_or_type_errors(ctrl.predict, obs)
        if err is None:
            actions = np.asarray(out[0])
            assert np.all(np.isfinite(actions)) and np.all(np.abs(actions) <= 1.0)


# --- snapshots -----------------------------------------------------------------------------

SNAP_VALUES = st.one_of(
    st.sampled_from([1e308, -1e308, 1e30, -1.0, 0.0, 2**32 - 1, 2**32, 2**64 - 1, 2**64, -(2**63), 10**30]),
    st.floats(allow_nan=False, allow_infinity=False), st.integers(-(2**70), 2**70),
    st.none(), st.booleans(), st.text(max_size=4), st.just([]), st.just({}),
)


def _paths(value: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(value, dict):
        for k, v in value.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out += _paths(v, (*prefix, i))
    return out


def _mutate(doc: Any, path: tuple[Any, ...], value: Any, delete: bool) -> Any:
    if not path:
        return value
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    if delete and isinstance(parent, dict):
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    return doc


@pytest.fixture(scope="module")
def snapshot_env() -> tuple[auv_gym.TrackingEnv, str]:
    env = auv_gym.TrackingEnv(**{**auv_gym.PRESETS["auv_gym/RandomTrackingDR-v1"], "horizon_s": 2.0})
    env.reset(seed=3)
    for _ in range(5):
        env.step(np.array([0.3, -0.2], np.float32))
    return env, env._kernel.snapshot_json()


def _tamper(snap: str, data: st.DataObject) -> tuple[tuple[Any, ...], str]:
    doc = json.loads(snap)
    path = data.draw(st.sampled_from(_paths(doc)[1:]))
    return path, json.dumps(_mutate(doc, path, data.draw(SNAP_VALUES), data.draw(st.booleans())))


@fuzz(300)
@given(data=st.data())
def test_tampered_snapshots_raise_only_value_or_type_errors(snapshot_env: tuple[auv_gym.TrackingEnv, str],
                                                              data: st.DataObject) -> None:
    env, snap = snapshot_env
    _, text = _tamper(snap, data)
    only_value_or_type_errors(env._kernel.restore_json, text)
    env._kernel.restore_json(snap)  # the original still restores


@fuzz(300)
@given(data=st.data())
def test_an_accepted_tampered_snapshot_plays_on_finitely_and_ends(snapshot_env: tuple[auv_gym.TrackingEnv, str],
                                                                  data: st.DataObject) -> None:
    env, snap = snapshot_env
    path, text = _tamper(snap, data)
    _, err = only_value_or_type_errors(env._kernel.restore_json, text)
    try:
        if err is None:
            for _ in range(env.max_episode_steps + 1):
                try:
                    obs, reward, term, trunc, _ = env.step(np.zeros(2, np.float32))
                except gym.error.ResetNeeded:
                    break
                assert np.all(np.isfinite(obs)) and math.isfinite(reward), f"non-finite after changing {path}"
                if term or trunc:
                    break
            else:
                pytest.fail(f"a restored snapshot ({path} changed) never ends")
    finally:
        env._kernel.restore_json(snap)


@fuzz(40)
@given(text=st.one_of(st.text(max_size=40), st.sampled_from(["", "{}", "[]", "null", "{" * 500, "[" * 2000])))
def test_garbage_snapshots_raise_only_value_or_type_errors(snapshot_env: tuple[auv_gym.TrackingEnv, str],
                                                             text: str) -> None:
    env, snap = snapshot_env
    only_value_or_type_errors(env._kernel.restore_json, text)
    env._kernel.restore_json(snap)
