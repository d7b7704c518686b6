"""The measurements of ``auv-gym perf`` (see :mod:`auv_gym.perf`)."""

from __future__ import annotations

import argparse
import copy
import ctypes
import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import auv_gym
from auv_gym import _core
from auv_gym.envs._batch import column_buffers
from auv_gym.envs.vector import TrackingVectorEnv
from auv_gym.perf.numpy_env import NumpyTrackingVectorEnv, PyTrackingEnv
from auv_gym.randomization import PRESETS as RANDOMIZATION_PRESETS

ENV_ID = "auv_gym/Tracking-v0"
# ControllerParams::PAPER_CASE2 (SPEC §6): the NFTSM gains of the paper's circle case
NFTSM = {"g_x": 2.0, "g_y": 2.0, "h_x": 0.5, "h_y": 0.5, "alpha1": 1.0, "alpha2": 1.5, "beta1": 1.5, "beta2": 2.0,
         "gamma1": 7 / 3, "gamma2": 5 / 3, "k1": 10.0, "k2": 10.0, "l1": 10.0, "l2": 10.0, "phi": 0.01,
         "ue_int0": 0.05, "den_min": 0.01}

Work = Callable[[int], int]
"""Runs ``k`` iterations and returns the number of env-steps (or controller steps) done."""

#: Bytes that glibc's ``malloc`` keeps at the top of the heap when it trims (``M_TOP_PAD``),
#: set by :func:`steady_heap` for the whole run. With the default (128 KiB), the batched NumPy
#: implementation's temporaries, about 2.5 MiB per step at N = 4096, go back to the system when
#: a step frees them and are faulted in again by the next (about 650 minor page faults per
#: step), unless an allocation of some other measurement of the same run sits above them in the
#: heap. That made the NumPy row, and the ratio of the native env to it, depend on which other
#: rows a run measured: 0.8 M against 1.5 M env-steps/s at N = 4096 on one host
#: (``docs/performance.md``, "The NumPy baseline and the heap").
HEAP_TOP_PAD = 64 << 20

_M_TOP_PAD = -2  # glibc <malloc.h>


def steady_heap(pad: int = HEAP_TOP_PAD) -> int | None:
    """Sets glibc's ``M_TOP_PAD`` to ``pad`` bytes (:data:`HEAP_TOP_PAD`), so that no measurement
    of the run pays for the heap being trimmed and grown again between its steps. Returns ``pad``,
    or ``None`` where the C library is not glibc or the call fails (then nothing is changed)."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return None
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return None
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return pad if mallopt(_M_TOP_PAD, pad) == 1 else None


def calibrate(work: Work, min_time: float) -> int:
    """Iterations of ``work`` that take about ``min_time`` seconds (this also warms it up)."""
    k, elapsed = 1, 0.0
    while True:
        t0 = time.perf_counter()
        work(k)
        elapsed = time.perf_counter() - t0
        if elapsed >= min_time / 4 or k >= 1 << 24:
            break
        k *= 4
    return max(1, int(k * min_time / max(elapsed, 1e-9)))


def measure_all(works: dict[str, Work], repeats: int, min_time: float) -> dict[str, dict[str, Any]]:
    """Median rate (steps/s) of every work. The repeats are interleaved (every work once per
    round), so a slow spell of a shared machine hits all measurements alike."""
    iters = {}
    for key, w in works.items():
        iters[key] = calibrate(w, min_time)
    rates: dict[str, list[float]] = {key: [] for key in works}
    for r in range(repeats):
        for key, w in works.items():
            t0 = time.perf_counter()
            steps = w(iters[key])
            rates[key].append(steps / (time.perf_counter() - t0))
        print(f"  round {r + 1}/{repeats} done", flush=True)
    return {key: {"median": statistics.median(v), "rates": v, "iterations": iters[key]} for key, v in rates.items()}


def _actions(n: int, count: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [a for a in rng.uniform(-1.0, 1.0, size=(count, n, 2)).astype(np.float32)]


def _single_steps(env: Any) -> Work:
    acts = [a[0] for a in _actions(1, 4096)]
    env.reset(seed=0)

    def work(k: int) -> int:
        step, reset, m = env.step, env.reset, len(acts)
        for j in range(k):
            _, _, term, trunc, _ = step(acts[j % m])
            if term or trunc:
                reset()
        return k

    return work


def _single_steps_of(make: Callable[..., Any], *args: Any) -> Work:
    return _single_steps(make(*args))


def _vector_steps_of(n: int, make: Callable[..., Any], *args: Any, **kwargs: Any) -> Work:
    return _vector_steps(make(*args, **kwargs), n)


def _vector_steps(env: Any, n: int) -> Work:
    acts = _actions(n, 16)
    env.reset(seed=0)

    def work(k: int) -> int:
        step, m = env.step, len(acts)
        for j in range(k):
            step(acts[j % m])
        return k * n

    return work


class _Noop(gym.Env[np.ndarray, np.ndarray]):
    """A do-nothing env with the tracking env's spaces and info: the floor of gymnasium.make."""

    def __init__(self, **kwargs: Any) -> None:
        ref = auv_gym.TrackingEnv(**kwargs)
        self.observation_space = ref.observation_space
        self.action_space = ref.action_space
        self._obs = np.zeros(17, dtype=np.float32)

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        return self._obs.copy(), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        return self._obs.copy(), 0.0, False, False, {"tau_u": 0.0, "tau_r": 0.0, "x_e": 0.0, "y_e": 0.0,
                                                     "pos_error": 0.0, "t": 0.0, "diverged": False,
                                                     "lost_track": False}


def _kernel_cols(n: int, threads: int) -> Work:
    """``Kernel.step_cols`` into preallocated buffers: the Rust step plus the call."""
    k = _core.Kernel(auv_gym.default_config(), n, "next_step", threads)
    b = column_buffers(k, n)
    obs, rew, flags, info = b.obs, b.reward, b.flags, b.info
    k.reset_all_cols(list(range(n)), obs, rew, flags, info)
    acts = _actions(n, 16)

    def work(m: int) -> int:
        step = k.step_cols
        for j in range(m):
            step(acts[j % 16], obs, rew, flags, info)
        return m * n

    return work


def _evaluation(n: int, threads: int) -> Work:
    cfg = auv_gym.default_config()
    k = _core.Kernel(cfg, n, "disabled", threads)
    params = dict(NFTSM)

    def work(m: int) -> int:
        done = 0
        for j in range(m):
            _, decisions = k.rollout_baseline(params, None, 1, [j * n + i for i in range(n)])
            done += decisions
        return done

    return work


#: The paths people train on, measured against the fixed reference of PaperCircle-v1: the
#: random reference, each field of the ``"dr"`` randomisation preset alone on top of it, and
#: the whole preset (key, label, vector-env kwargs).
PAPER_CIRCLE = "auv_gym/PaperCircle-v1"
RANDOM_TRACKING = "auv_gym/RandomTracking-v1"
RANDOM_TRACKING_DR = "auv_gym/RandomTrackingDR-v1"
#: Task version 2 of the same two: the random reference vectorised, the portable numerics.
RANDOM_TRACKING_V2 = "auv_gym/RandomTracking-v2"
RANDOM_TRACKING_DR_V2 = "auv_gym/RandomTrackingDR-v2"
#: Task version 4 of the DR path: the counter-based random streams, drawn across lanes.
RANDOM_TRACKING_DR_V4 = "auv_gym/RandomTrackingDR-v4"
#: Task version 5 of the DR path: version 4 with the single-precision normals.
RANDOM_TRACKING_DR_V5 = "auv_gym/RandomTrackingDR-v5"
DR_FIELDS: tuple[tuple[str, str], ...] = (
    ("accel", "Gauss-Markov accelerations"),
    ("current", "random current with slow variation"),
    ("obs_noise", "observation noise"),
    ("actuator", "actuator lag and delay"),
    ("params", "parameter scaling"),
)


def realistic_paths() -> list[tuple[str, str, dict[str, Any]]]:
    """The rows of the realistic-paths table: ``(key, label, TrackingVectorEnv kwargs)``; the
    single fields are taken from :data:`auv_gym.randomization.PRESETS` ``["dr"]``."""
    dr: dict[str, Any] = dict(RANDOMIZATION_PRESETS["dr"])
    paths = [
        ("paper_circle", "PaperCircle-v1 (fixed reference)", dict(auv_gym.PRESETS[PAPER_CIRCLE])),
        ("random", "RandomTracking-v1 (a random reference per episode)", dict(auv_gym.PRESETS[RANDOM_TRACKING])),
        ("random_v2", "RandomTracking-v2 (the same, vectorised portable numerics)",
         dict(auv_gym.PRESETS[RANDOM_TRACKING_V2])),
    ]
    for field, label in DR_FIELDS:
        kwargs = {**auv_gym.PRESETS[RANDOM_TRACKING], "randomization": {field: copy.deepcopy(dr[field])}}
        paths.append((f"random+{field}", f"RandomTracking-v1 + {label} (`{field}`)", kwargs))
    paths.append(("dr", "RandomTrackingDR-v1 (the `dr` preset)", dict(auv_gym.PRESETS[RANDOM_TRACKING_DR])))
    paths.append(("dr_v2", "RandomTrackingDR-v2 (the `dr` preset, task version 2)",
                  dict(auv_gym.PRESETS[RANDOM_TRACKING_DR_V2])))
    paths.append(("dr_v4", "RandomTrackingDR-v4 (the `dr` preset, task version 4: counter-based streams)",
                  dict(auv_gym.PRESETS[RANDOM_TRACKING_DR_V4])))
    paths.append(("dr_v5", "RandomTrackingDR-v5 (the `dr` preset, task version 5: single-precision normals)",
                  dict(auv_gym.PRESETS[RANDOM_TRACKING_DR_V5])))
    return paths


#: The envs whose reset cost is measured (key, label, registered id).
RESET_PATHS: tuple[tuple[str, str, str], ...] = (
    ("random", "RandomTracking-v1", RANDOM_TRACKING),
    ("random_v2", "RandomTracking-v2", RANDOM_TRACKING_V2),
    ("dr", "RandomTrackingDR-v1", RANDOM_TRACKING_DR),
    ("dr_v2", "RandomTrackingDR-v2", RANDOM_TRACKING_DR_V2),
    ("dr_v4", "RandomTrackingDR-v4", RANDOM_TRACKING_DR_V4),
    ("dr_v5", "RandomTrackingDR-v5", RANDOM_TRACKING_DR_V5),
)


def _resets(n: int, env_id: str) -> Work:
    """``Kernel.reset_all_cols`` of ``n`` envs on one thread, with fresh seeds each call: the
    per-env reset (reference, start and randomisation drawn for a new episode) that an
    autoreset runs, plus one call; counts ``n`` resets per call."""
    k = _core.Kernel(auv_gym.build_config(**auv_gym.PRESETS[env_id]), n, "next_step", 1)
    b = column_buffers(k, n)
    obs, rew, flags, info = b.obs, b.reward, b.flags, b.info
    seeds: list[list[int | None]] = [list(range(j * n, (j + 1) * n)) for j in range(8)]

    def work(m: int) -> int:
        reset = k.reset_all_cols
        for j in range(m):
            reset(seeds[j % 8], obs, rew, flags, info)
        return m * n

    return work


def cpu_name() -> str:
    """The CPU model (``lscpu``'s model name) or the platform's description."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def main(args: argparse.Namespace) -> int:
    sizes = [1, 64] if args.quick else list(args.sizes)
    repeats = 1 if args.quick else args.repeats
    min_time = 0.02 if args.quick else args.min_time
    sync_max = 64 if args.quick else args.sync_max
    works: dict[str, Work] = {}
    realistic_only = bool(getattr(args, "realistic_only", False))
    heap_top_pad = steady_heap()

    def m(key: str, make: Callable[..., Work], *args: Any, **kwargs: Any) -> None:
        if realistic_only and not key.startswith(("real/", "reset/")):
            return
        works[key] = make(*args, **kwargs)

    if "auv_gym_perf/Noop-v0" not in gym.registry:
        gym.register("auv_gym_perf/Noop-v0", entry_point="auv_gym.perf.bench:_Noop")
    m("single/bare", _single_steps_of, auv_gym.TrackingEnv)
    m("single/make", _single_steps_of, gym.make, ENV_ID)
    m("single/noop_make", _single_steps_of, gym.make, "auv_gym_perf/Noop-v0")
    m("single/python", _single_steps_of, PyTrackingEnv)
    for n in sizes:
        for t in (1, 2):
            m(f"native/{n}/{t}", _vector_steps_of, n, TrackingVectorEnv, n, num_threads=t)
        m(f"native_nocopy/{n}/1", _vector_steps_of, n, TrackingVectorEnv, n, num_threads=1, copy=False)
        m(f"native_auto/{n}", _vector_steps_of, n, TrackingVectorEnv, n)
        m(f"numpy/{n}", _vector_steps_of, n, NumpyTrackingVectorEnv, n)
        if n <= sync_max:
            m(f"sync/{n}", _vector_steps_of, n, gym.make_vec, ENV_ID, num_envs=n, vectorization_mode="sync")
    for n in sorted({64, *sizes}):
        m(f"kernel/{n}/1", _kernel_cols, n, 1)
    big = max(sizes)
    m(f"kernel/{big}/2", _kernel_cols, big, 2)
    eval_n = 64 if args.quick else 1024
    for t in (1, 2):
        m(f"eval/{eval_n}/{t}", _evaluation, eval_n, t)
    real_sizes = REALISTIC_SIZES_QUICK if args.quick else REALISTIC_SIZES
    for n in real_sizes:
        for key, _, kwargs in realistic_paths():
            for t in (1, 2):
                m(f"real/{key}/{n}/{t}", _vector_steps_of, n, TrackingVectorEnv, n, num_threads=t, **kwargs)
    reset_n = real_sizes[0]
    for key, _, env_id in RESET_PATHS:
        m(f"reset/{key}/{reset_n}", _resets, reset_n, env_id)
    print(f"{len(works)} measurements, {repeats} interleaved rounds of about {min_time} s each", flush=True)
    res = measure_all(works, repeats, min_time)
    realistic = build_realistic(res, real_sizes, reset_n)
    report: dict[str, Any] = ({"markdown": ""} if realistic_only
                              else build_report(res, sizes, sync_max, eval_n, heap_top_pad))
    report["heap_top_pad"] = heap_top_pad
    report["realistic"] = realistic
    report["markdown"] += ("" if realistic_only else "\n") + realistic["markdown"]
    print()
    print(report["markdown"])
    for path, text in ((args.json, json.dumps(report, indent=1)), (args.markdown, report["markdown"])):
        if path:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            Path(path).write_text(text)
    return 0


#: Batch sizes of the realistic-paths table (``--quick``: small ones, the same table).
REALISTIC_SIZES = (1024, 4096)
REALISTIC_SIZES_QUICK = (64, 256)


def _ns_stats(rates: list[float]) -> dict[str, float]:
    """Nanoseconds per env-step (or per reset) over the interleaved repeats: median, min, max."""
    ns = [1e9 / r for r in rates]
    return {"median": statistics.median(ns), "min": min(ns), "max": max(ns)}


def _fmt_ns(st: dict[str, float]) -> str:
    return f"{st['median']:.0f} ({st['min']:.0f}–{st['max']:.0f})"


def build_realistic(res: dict[str, Any], sizes: tuple[int, ...], reset_n: int) -> dict[str, Any]:
    """The realistic-paths section: ns per env-step of every path of :func:`realistic_paths`
    on 1 and 2 threads, as a ratio to PaperCircle-v1 at the same N and threads, the 2-thread
    speed-up, and the reset cost."""
    rows: list[dict[str, Any]] = []
    repeats = len(next(iter(res.values()))["rates"])
    lines = [
        f"Nanoseconds per env-step, median (min–max) of {repeats} interleaved repeats (lower is better); "
        "× PaperCircle-v1: the median over PaperCircle-v1's at the same N and threads; "
        "2 threads / 1 thread: the speed-up (higher is better).",
        "",
        "| env | N | 1 thread, ns/env-step | × PaperCircle-v1 | 2 threads, ns/env-step | × PaperCircle-v1 "
        "| 2 threads / 1 thread |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for n in sizes:
        base = {t: _ns_stats(res[f"real/paper_circle/{n}/{t}"]["rates"])["median"] for t in (1, 2)}
        for key, label, _ in realistic_paths():
            ns = {str(t): _ns_stats(res[f"real/{key}/{n}/{t}"]["rates"]) for t in (1, 2)}
            vs = {str(t): ns[str(t)]["median"] / base[t] for t in (1, 2)}
            two = ns["1"]["median"] / ns["2"]["median"]
            rows.append({"path": key, "label": label, "n": n, "ns_per_env_step": ns, "vs_paper_circle": vs,
                         "two_over_one": two})
            lines.append(f"| {label} | {n} | {_fmt_ns(ns['1'])} | {vs['1']:.1f}× | {_fmt_ns(ns['2'])} | "
                         f"{vs['2']:.1f}× | {two:.2f}× |")
    lines += [
        "",
        f"| reset (`Kernel.reset_all_cols` of {reset_n} envs, 1 thread) | ns per env reset |",
        "|---|---:|",
    ]
    resets = []
    for key, label, _ in RESET_PATHS:
        st = _ns_stats(res[f"reset/{key}/{reset_n}"]["rates"])
        resets.append({"path": key, "label": label, "n": reset_n, "ns_per_reset": st})
        lines.append(f"| {label} | {_fmt_ns(st)} |")
    return {"sizes": list(sizes), "rows": rows, "resets": resets, "markdown": "\n".join(lines) + "\n"}


def _fmt_rate(r: float) -> str:
    if r >= 1e6:
        return f"{r / 1e6:.1f} M"
    if r >= 1e3:
        return f"{r / 1e3:.0f} k"
    return f"{r:.0f}"


def _fmt_time(seconds: float) -> str:
    return f"{seconds * 1e6:.2f} µs" if seconds < 1e-3 else f"{seconds * 1e3:.2f} ms"


def build_report(res: dict[str, Any], sizes: list[int], sync_max: int, eval_n: int,
                 heap_top_pad: int | None = None) -> dict[str, Any]:
    med = {k: v["median"] for k, v in res.items()}
    probe = _core.Kernel(auv_gym.default_config(), 1)
    machine = {
        "cpu": cpu_name(),
        "cores": os.cpu_count(),
        "simd": probe.simd_level,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
        "auv_gym": auv_gym.__version__,
        "parallel_min_envs": _core.PARALLEL_MIN_ENVS,
        "heap_top_pad": heap_top_pad,
    }
    heap = ("glibc heap top pad not set" if heap_top_pad is None
            else f"glibc heap top pad {heap_top_pad >> 20} MiB")
    lines = [
        f"Machine: {machine['cpu']}, {machine['cores']} cores, SIMD {machine['simd']}; Python "
        f"{machine['python']}, NumPy {machine['numpy']}, Gymnasium {machine['gymnasium']}; {heap}. Medians of "
        f"{len(next(iter(res.values()))['rates'])} interleaved repeats, env-steps per second (higher is better).",
        "",
        "| env | " + " | ".join(f"N = {n}" for n in sizes) + " |",
        "|---|" + "---:|" * len(sizes),
    ]

    def row(label: str, key: Callable[[int], str]) -> None:
        cells = [_fmt_rate(med[key(n)]) if key(n) in med else "" for n in sizes]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")

    row("native vector env, 1 thread", lambda n: f"native/{n}/1")
    row("native vector env, 2 threads", lambda n: f"native/{n}/2")
    row("native vector env, automatic threads", lambda n: f"native_auto/{n}")
    row("native vector env, 1 thread, `copy=False`", lambda n: f"native_nocopy/{n}/1")
    row("`Kernel.step_cols` (no Python env layer), 1 thread", lambda n: f"kernel/{n}/1")
    row("NumPy implementation (batched)", lambda n: f"numpy/{n}")
    row("`SyncVectorEnv` over `TrackingEnv`", lambda n: f"sync/{n}")
    lines += [
        "",
        "| single env | steps/s | time per step |",
        "|---|---:|---:|",
    ]
    for label, key in [("`TrackingEnv.step` (bare)", "single/bare"), ("through `gymnasium.make`", "single/make"),
                       ("no-op env through `gymnasium.make` (wrapper floor)", "single/noop_make"),
                       ("pure-Python implementation", "single/python")]:
        lines.append(f"| {label} | {_fmt_rate(med[key])} | {_fmt_time(1 / med[key])} |")
    ev1, ev2 = med[f"eval/{eval_n}/1"], med[f"eval/{eval_n}/2"]
    lines += [
        f"| batched NFTSM evaluation, {eval_n} envs × 600 steps, 1 thread (controller-steps/s) | "
        f"{_fmt_rate(ev1)} | {_fmt_time(1 / ev1)} |",
        f"| batched NFTSM evaluation, 2 threads | {_fmt_rate(ev2)} | {_fmt_time(1 / ev2)} |",
    ]
    # targets
    n_mid = 4096 if 4096 in sizes else sizes[-1]
    big = max(sizes)
    per_env = 1 / med[f"kernel/{n_mid}/1"]
    call64 = 64 / med["kernel/64/1"]
    vec64 = 64 / med["native/64/1"] if "native/64/1" in med else float("nan")
    targets = [
        (f"native N={n_mid} 1 thread / NumPy N={n_mid}", med[f"native/{n_mid}/1"] / med[f"numpy/{n_mid}"], ">= 15"),
        (f"native N={n_mid} 1 thread, env-steps/s", med[f"native/{n_mid}/1"], ">= 30 M"),
        (f"native N={big}: 2 threads / 1 thread", med[f"native/{big}/2"] / med[f"native/{big}/1"], ">= 1.7"),
        (f"kernel N={big}: 2 threads / 1 thread", med[f"kernel/{big}/2"] / med[f"kernel/{big}/1"], ">= 1.7"),
        ("single env via gymnasium.make / pure Python", med["single/make"] / med["single/python"], ">= 30"),
        ("single env via gymnasium.make, time per step", 1 / med["single/make"], "<= 1 µs"),
        ("Kernel.step_cols at N=64: call time - 64 × per-env time at N="
         f"{n_mid}", call64 - 64 * per_env, "<= 3 µs"),
        ("native vector env step at N=64: time - 64 × per-env time", vec64 - 64 * per_env, "<= 3 µs"),
        ("batched NFTSM evaluation, 1 thread, controller-steps/s", ev1, ">= 10 M"),
    ]
    lines += ["", "| target | measured | required |", "|---|---:|---:|"]
    out_targets = []
    for label, value, need in targets:
        shown = (_fmt_time(value) if "µs" in need else _fmt_rate(value) if "M" in need else f"{value:.2f}×")
        lines.append(f"| {label} | {shown} | {need} |")
        out_targets.append({"target": label, "value": value, "required": need})
    return {"machine": machine, "results": res, "targets": out_targets, "markdown": "\n".join(lines) + "\n"}
