"""Results on the portable numerics do not depend on the C library's maths functions.

The test builds a small shared library that overrides the C library's ``sin``, ``cos``,
``sincos``, ``exp``, ``expm1``, ``log``, ``atan2``, ``hypot`` and ``pow`` with results one ulp
above the real ones (the kind of difference another C library gives), and runs the same probe
with and without it in ``LD_PRELOAD``. What is promised to be platform-independent (task
versions 2 and 3, benchmark suites v1 and v2, the latter with learned agents on the portable
inference, the robustness study, the paper reproduction) must give the
same bits; what runs on the legacy numerics (task version 1, suite v0) must change, which shows
that the override reached the kernel.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="LD_PRELOAD is Linux's")

PERTURB_C = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
typedef double (*f1)(double);
typedef double (*f2)(double, double);
static double up(double y) { return isfinite(y) && y != 0.0 ? nextafter(y, INFINITY) : y; }
#define ONE(f) double f(double x) { static f1 r; if (!r) r = (f1)dlsym(RTLD_NEXT, #f); return up(r(x)); }
#define TWO(f) double f(double x, double y) { static f2 r; if (!r) r = (f2)dlsym(RTLD_NEXT, #f); return up(r(x, y)); }
ONE(sin) ONE(cos) ONE(exp) ONE(expm1) ONE(log) TWO(atan2) TWO(hypot) TWO(pow)
void sincos(double x, double *s, double *c) { *s = sin(x); *c = cos(x); }
"""

PROBE = r"""
import hashlib, json, math
import numpy as np, gymnasium as gym
import auv_gym
from auv_gym.benchmark import run_benchmark
from auv_gym.reproduce import run_cases
from auv_gym.robustness import Factor, sweep

def digest(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()

out = {"libm_sin_1": math.sin(1.0).hex()}
for env_id in ("auv_gym/RandomTrackingDR-v1", "auv_gym/RandomTracking-v1", "auv_gym/RandomTrackingDR-v2",
               "auv_gym/RandomTrackingDR-v3", "auv_gym/RandomTracking-v3"):
    env = gym.make_vec(env_id, num_envs=8, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    parts = [obs]
    for _ in range(300):
        obs, r, te, tr, _ = env.step(rng.uniform(-1, 1, size=env.action_space.shape).astype(np.float32))
        parts += [obs, r, te, tr]
    out[env_id] = digest(*parts)
    env.close()
lawn = {"kind": "lawnmower", "direction_rad": 0.3}
env = gym.make("auv_gym/Tracking-v3", trajectory=lawn)
out["lawnmower-v3 bounds"] = digest(env.observation_space.low, env.observation_space.high)
scen = ["paper_line", "paper_circle", "random_disturbed", "lawnmower_calm", "circle_calm", "random_fast"]
for suite in ("v0", "v1"):
    res = run_benchmark(["nftsm", "ntsmc"], suite=suite, scenarios=scen, episodes=2, progress=False)
    out["suite " + suite] = hashlib.sha256(res.to_json().encode()).hexdigest()
# learned agents on the portable inference (PPO: tanh layers; SAC: ReLU layers and a tanh squash)
res = run_benchmark(["ppo_v3_seed0", "sac_v3_seed0"], suite="v2", scenarios=scen[:3], episodes=2, progress=False)
out["suite v2 agents"] = hashlib.sha256(res.to_json().encode()).hexdigest()
rob = sweep(["ntsmc"], [Factor("mass_scale", (0.9, 1.1))], episodes=2, progress=False,
            randomization="dr")
out["robustness"] = hashlib.sha256(json.dumps(rob, sort_keys=True).encode()).hexdigest()
traces = run_cases(dt_s=1e-3)
out["reproduce"] = digest(*[np.asarray(v, dtype=float) for key in sorted(traces)
                            for _, v in sorted(traces[key].items()) if np.ndim(v) == 1])
print(json.dumps(out))
"""

PORTABLE = ["auv_gym/RandomTrackingDR-v2", "auv_gym/RandomTrackingDR-v3", "auv_gym/RandomTracking-v3",
            "lawnmower-v3 bounds", "suite v1", "suite v2 agents", "robustness", "reproduce"]
LEGACY = ["auv_gym/RandomTrackingDR-v1", "auv_gym/RandomTracking-v1", "suite v0"]


@pytest.fixture(scope="module")
def perturbed_libm(tmp_path_factory: pytest.TempPathFactory) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc is not None, "a C compiler (cc) is needed to build the perturbed maths library"
    folder = tmp_path_factory.mktemp("libm")
    src = folder / "perturb.c"
    src.write_text(PERTURB_C)
    lib = folder / "perturb.so"
    # -fno-builtin: otherwise sin(x) and cos(x) of the same x become a call to sincos, itself
    subprocess.run([cc, "-shared", "-fPIC", "-O2", "-fno-builtin", "-o", str(lib), str(src), "-ldl", "-lm"],
                   check=True)
    return lib


def _probe(preload: Path | None) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("LD_PRELOAD", None)
    if preload is not None:
        env["LD_PRELOAD"] = str(preload)
    root = Path(__file__).resolve().parents[1]
    env["PYTHONPATH"] = os.pathsep.join([str(root), env.get("PYTHONPATH", "")])
    proc = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return dict(json.loads(proc.stdout.strip().splitlines()[-1]))


@pytest.mark.slow
def test_portable_results_do_not_depend_on_the_c_maths_library(perturbed_libm: Path) -> None:
    plain, perturbed = _probe(None), _probe(perturbed_libm)
    # the override is in effect: Python's own math.sin moved by one ulp
    assert perturbed["libm_sin_1"] != plain["libm_sin_1"]
    unmoved = [k for k in LEGACY if perturbed[k] == plain[k]]
    assert not unmoved, f"the legacy numerics did not see the perturbed maths library: {unmoved}"
    differ = [k for k in PORTABLE if perturbed[k] != plain[k]]
    assert not differ, f"results that must be platform-independent changed with the C maths library: {differ}"


def test_the_paper_line_preset_is_the_kernels_constant() -> None:
    """The preset's speed and direction are literals with the correctly rounded values of
    ``hypot(0.5, 0.25)`` and ``atan2(0.25, 0.5)``, the bits of ``Line::PAPER`` in the kernel."""
    from fractions import Fraction

    from auv_gym.config import TRAJECTORY_PRESETS

    line = TRAJECTORY_PRESETS["paper_line"]
    speed = line["speed_m_s"]
    # correctly rounded square root of 0.3125: the nearest double to the exact value
    exact = Fraction(5, 16)
    assert all(abs(Fraction(speed) ** 2 - exact) <= abs(Fraction(x) ** 2 - exact)
               for x in (math.nextafter(speed, 0), math.nextafter(speed, 1)))
    # atan(1/2) to 36 digits; the literal is the nearest double to it
    atan_half = Fraction("0.463647609000806116214256231461214402")
    d = line["direction_rad"]
    assert all(abs(Fraction(d) - atan_half) < abs(Fraction(x) - atan_half)
               for x in (math.nextafter(d, 0), math.nextafter(d, 1)))
