"""The baselines of ``auv-gym perf`` implement the same env (so the ratios compare like with
like), and the command produces its report. Nothing here is timed."""

from __future__ import annotations

import json
import math
import platform
import subprocess
import sys

import numpy as np
import pytest

import auv_gym
from auv_gym.cli import main as cli_main
from auv_gym.envs.vector import TrackingVectorEnv
from auv_gym.perf import bench
from auv_gym.perf.numpy_env import NumpyTrackingVectorEnv, PyTrackingEnv

#: Where ``bench.steady_heap`` can set the heap's top pad.
GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"


def test_numpy_and_python_baselines_reproduce_the_kernel() -> None:
    cfg = auv_gym.build_config(lost_track_m=50.0, horizon_s=6.0)
    n = 6
    native = TrackingVectorEnv(n, lost_track_m=50.0, horizon_s=6.0)
    obs, _ = native.reset(seed=4)
    batched = NumpyTrackingVectorEnv(n, cfg)
    batched.reset(seed=0)
    batched.s = np.array(native.get_attr("state")).T.copy()
    singles = []
    for i in range(n):
        p = PyTrackingEnv(cfg)
        p.reset(seed=i)
        p.s = list(native.get_attr("state")[i])
        singles.append(p)
    rng = np.random.default_rng(1)
    for k in range(130):  # past the horizon: covers truncation and the NEXT_STEP reset step
        a = rng.uniform(-1.1, 1.1, size=(n, 2))
        o, r, te, tr, info = native.step(a)
        o2, r2, te2, tr2, info2 = batched.step(a)
        if k == 120:  # the reset step: initial states come from different generators
            assert np.all(r == 0) and np.all(r2 == 0) and not te2.any() and not tr2.any()
            break
        np.testing.assert_allclose(o2, o, rtol=1e-5, atol=1e-5, err_msg=f"step {k}")
        np.testing.assert_allclose(r2, r, rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(te2, te)
        np.testing.assert_array_equal(tr2, tr)
        np.testing.assert_allclose(info2["pos_error"], info["pos_error"], rtol=1e-9)
        for i, p in enumerate(singles):
            po, pr, pte, ptr, pinfo = p.step(a[i])
            np.testing.assert_allclose(po, o[i], rtol=1e-5, atol=1e-5)
            assert abs(pr - r[i]) <= 1e-9 and pte == te[i] and ptr == tr[i]
            assert abs(pinfo["t"] - info["t"][i]) < 1e-12


def test_perf_quick_writes_the_report(tmp_path) -> None:
    js, md = tmp_path / "perf.json", tmp_path / "perf.md"
    assert cli_main(["perf", "--quick", "--json", str(js), "--markdown", str(md)]) == 0
    report = json.loads(js.read_text())
    assert report["machine"]["cores"] >= 1 and report["machine"]["cpu"]
    assert report["heap_top_pad"] == report["machine"]["heap_top_pad"] == (bench.HEAP_TOP_PAD if GLIBC else None)
    assert {t["target"].split(",")[0] for t in report["targets"]} >= {"single env via gymnasium.make"}
    assert all(r["median"] > 0 for r in report["results"].values())
    text = md.read_text()
    assert "| native vector env, 1 thread |" in text and "| target | measured | required |" in text


def test_perf_quick_has_every_realistic_row(tmp_path) -> None:
    from auv_gym.perf.bench import DR_FIELDS, REALISTIC_SIZES_QUICK, RESET_PATHS, realistic_paths
    from auv_gym.randomization import PRESETS

    js, md = tmp_path / "perf.json", tmp_path / "perf.md"
    assert cli_main(["perf", "--quick", "--json", str(js), "--markdown", str(md)]) == 0
    real = json.loads(js.read_text())["realistic"]
    paths = realistic_paths()
    # one row per path and N, with each DR field exactly as in the "dr" preset
    assert [p[0] for p in paths] == ["paper_circle", "random", "random_v2", *(f"random+{f}" for f, _ in DR_FIELDS),
                                     "dr", "dr_v2", "dr_v4", "dr_v5"]
    assert next(p[2] for p in paths if p[0] == "random_v2")["task_version"] == 2
    for key, version in (("dr_v2", 2), ("dr_v4", 4), ("dr_v5", 5)):
        kw = next(p[2] for p in paths if p[0] == key)
        assert kw == {**next(p[2] for p in paths if p[0] == "dr"), "task_version": version}
    assert {f for f, _ in DR_FIELDS} == set(PRESETS["dr"])
    for field, _ in DR_FIELDS:
        kw = next(p[2] for p in paths if p[0] == f"random+{field}")
        assert kw["randomization"] == {field: dict(PRESETS["dr"])[field]}
    assert real["sizes"] == list(REALISTIC_SIZES_QUICK)
    assert [(r["path"], r["n"]) for r in real["rows"]] == [(p[0], n) for n in REALISTIC_SIZES_QUICK for p in paths]
    for r in real["rows"]:
        for t in ("1", "2"):
            st = r["ns_per_env_step"][t]
            assert math.isfinite(st["median"]) and 0 < st["min"] <= st["median"] <= st["max"], r
            assert math.isfinite(r["vs_paper_circle"][t]) and r["vs_paper_circle"][t] > 0, r
        assert math.isfinite(r["two_over_one"]) and r["two_over_one"] > 0, r
        if r["path"] == "paper_circle":
            assert r["vs_paper_circle"] == {"1": 1.0, "2": 1.0}
    assert [x["path"] for x in real["resets"]] == [p[0] for p in RESET_PATHS]
    for x in real["resets"]:
        st = x["ns_per_reset"]
        assert math.isfinite(st["median"]) and 0 < st["min"] <= st["median"] <= st["max"], x
    text = md.read_text()
    assert "| RandomTrackingDR-v1 (the `dr` preset) | 64 |" in text and "ns per env reset" in text
    assert text.count("| PaperCircle-v1 (fixed reference) |") == len(REALISTIC_SIZES_QUICK)
    assert "| RandomTracking-v2 (the same, vectorised portable numerics) | 64 |" in text
    assert "| RandomTracking-v2 |" in text


def test_perf_realistic_only_measures_that_table_alone(tmp_path) -> None:
    js = tmp_path / "perf.json"
    assert cli_main(["perf", "--quick", "--realistic-only", "--json", str(js)]) == 0
    report = json.loads(js.read_text())
    assert set(report) == {"markdown", "realistic", "heap_top_pad"}
    assert report["markdown"] == report["realistic"]["markdown"]
    assert "| RandomTracking-v2 (the same, vectorised portable numerics) | 64 |" in report["markdown"]


_FAULTS = """
import resource, sys
from auv_gym.perf import bench
from auv_gym.perf.numpy_env import NumpyTrackingVectorEnv
pad = bench.steady_heap() if sys.argv[1] == "pad" else None
work = bench._vector_steps_of(4096, NumpyTrackingVectorEnv, 4096)
work(3)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
work(20)
print(pad, (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 20)
"""


@pytest.mark.skipif(not GLIBC, reason="glibc's mallopt")
def test_steady_heap_keeps_the_numpy_baseline_from_faulting() -> None:
    """In a fresh process (the heap as a perf run starts with it), the NumPy baseline's steps
    fault its temporaries in again and again unless ``steady_heap`` has set the heap's top pad."""
    def faults(mode: str) -> tuple[str, float]:
        out = subprocess.run([sys.executable, "-c", _FAULTS, mode], capture_output=True, text=True, check=True)
        pad, per_step = out.stdout.split()
        return pad, float(per_step)

    (pad, padded), (none, bare) = faults("pad"), faults("bare")
    assert pad == str(bench.HEAP_TOP_PAD) and none == "None"
    assert padded <= 10, (padded, bare)
    assert bare > 10 * max(padded, 1.0), (padded, bare)
