"""The controller bindings take Python objects through the configuration's strict reader
(rust/py/src/config.rs ``checked``): gains, models and trajectories cross as dicts, never as
JSON text, and every error names the argument's dotted path, the value and what is allowed."""

from __future__ import annotations

import json
import math
import pickle
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from auv_gym import _core
from auv_gym.config import PARAMS_PRESETS, TRAJECTORY_PRESETS, build_config
from auv_gym.controllers import controller_params

P = controller_params("nftsm", "paper")
CIRCLE = dict(TRAJECTORY_PRESETS["paper_circle"])
LIM = (80.0, 50.0, 0.05)


def _controller(params: Any = P, nominal: Any = None) -> _core.Controller:
    return _core.Controller(params, nominal, *LIM)


def _simulate(params: Any = P, trajectory: Any = CIRCLE, **kw: Any) -> dict[str, Any]:
    return _core.simulate_closed_loop(params, trajectory, horizon_s=0.05, **kw)


def _without(d: dict[str, Any], key: str) -> dict[str, Any]:
    return {k: v for k, v in d.items() if k != key}


@pytest.mark.parametrize(
    ("call", "exc", "message"),
    [
        # the strict reader: NaN/inf, bool for a number, strings, JSON text
        (lambda: _controller({**P, "k1": math.nan}), ValueError, "invalid params.k1 = nan: must be finite"),
        (lambda: _simulate({**P, "k2": -math.inf}), ValueError, "invalid params.k2 = -inf: must be finite"),
        (lambda: _controller({**P, "k1": True}), TypeError, "params.k1 must be a real number, got true"),
        (lambda: _controller(json.dumps(P)), TypeError, "params is a dict of controller parameters, not JSON text"),
        (lambda: _simulate(P, json.dumps(CIRCLE)), TypeError, "trajectory is a trajectory dict, not JSON text"),
        (lambda: _core.eval_trajectory({**CIRCLE, "radius_m": "big"}, [0.0]), TypeError,
         'trajectory.radius_m must be a real number, got "big"'),
        (lambda: _core.eval_trajectory({**CIRCLE, "omega_rad_s": math.inf}, [0.0]), ValueError,
         "invalid trajectory.omega_rad_s = inf: must be finite"),
        # the range checks of each type, named under the argument
        (lambda: _controller({**P, "k1": -1.0}), ValueError,
         "invalid params.k1 = -1: must be finite and in (0, 1000000]"),
        (lambda: _controller(P, {**PARAMS_PRESETS["paper"], "m_kg": -3.0}), ValueError,
         "invalid nominal.m_kg = -3: must be finite and in [0.001, 1000000]"),
        (lambda: _simulate(plant={**PARAMS_PRESETS["paper"], "xu_kg_s": 3.0}), ValueError,
         "invalid plant.xu_kg_s = 3: must be finite and in [-1000000, 0]"),
        (lambda: _simulate(P, {**CIRCLE, "radius_m": -1.0}), ValueError,
         "invalid trajectory.radius_m = -1: must be finite and in (0, 10000]"),
        (lambda: _core.check_controller_params({**P, "gamma2": 2.5}, "controller"), ValueError,
         "invalid controller.gamma2 = 2.5: must be finite and in (1, 2)"),
        (lambda: _core.check_controller_params({**P, "gamma2": 2.5}), ValueError,
         "invalid params.gamma2 = 2.5: must be finite and in (1, 2)"),
        # missing and unknown fields, unknown kinds
        (lambda: _controller(_without(P, "phi")), ValueError, "missing field `phi` (in params)"),
        (lambda: _simulate(P, {**CIRCLE, "kind": "spiral"}), ValueError,
         "invalid trajectory.kind: unknown variant `spiral`, expected one of `line`, `circle`, `lemniscate`, "
         "`lawnmower`, `random_smooth`"),
    ],
)
def test_errors_name_the_dotted_path_the_value_and_the_range(call: Callable[[], object], exc: type[Exception],
                                                               message: str) -> None:
    with pytest.raises(exc) as e:
        call()
    assert str(e.value) == message


def test_an_unknown_gain_is_named_with_the_allowed_ones() -> None:
    with pytest.raises(ValueError, match=r"^unknown field `kappa`, expected one of `g_x`.*\(in params\.kappa\)$"):
        _controller({**P, "kappa": 1.0})


def test_the_evaluation_names_range_errors_under_its_argument_too() -> None:
    k = _core.Kernel(build_config(horizon_s=0.5), 2)
    with pytest.raises(ValueError, match=r"^invalid params\.k1 = -1: must be finite and in \(0, 1000000\]$"):
        k.rollout_baseline({**P, "k1": -1.0})
    with pytest.raises(ValueError, match=r"^invalid nominal\.m_kg = -3: "):
        k.rollout_baseline(P, nominal={**PARAMS_PRESETS["paper"], "m_kg": -3.0})


def test_numpy_scalars_cross_as_the_floats_they_hold() -> None:
    obs = np.random.default_rng(0).normal(size=(3, int(_core.OBS_DIM))).astype(np.float32)
    obs[:, 2:4] = [[1.0, 0.0]] * 3  # cos psi, sin psi
    a = _core.Controller(P, None, *LIM, 3).predict(obs)
    b = _core.Controller({k: np.float64(v) for k, v in P.items()}, None, *LIM, 3).predict(obs)
    assert a.dtype == np.float32 and np.array_equal(a, b)
    sa = _simulate()
    sb = _simulate({k: np.float64(v) for k, v in P.items()}, {k: (np.float64(v) if isinstance(v, float) else v)
                                                            for k, v in CIRCLE.items()})
    assert all(np.array_equal(sa[k], sb[k]) for k in sa)


def test_dicts_come_back_in_the_schema_order_and_pickle() -> None:
    c = _controller(P, PARAMS_PRESETS["paper"])
    assert c.params() == P and list(c.params()) == list(P)
    assert c.nominal() == dict(PARAMS_PRESETS["paper"])
    assert _core.controller_preset("paper_case1") == P
    assert _core.check_controller_params(P) == P
    clone = pickle.loads(pickle.dumps(c))
    assert clone.params() == P and clone.nominal() == c.nominal() and clone.limits == c.limits


def test_the_kernel_trajectory_is_a_dict_that_evaluates_as_the_step_does() -> None:
    k = _core.Kernel(build_config(trajectory="paper_circle", horizon_s=1.0), 1)
    traj = k.trajectory(0)
    assert traj == CIRCLE
    t = [0.0, 0.3, 0.75]
    assert _core.eval_trajectory(traj, t) == [k.reference(0, x) for x in t]
