"""Faults at the Rust boundary (issue 14, items 1, 2 and 6): sizes that do not fit in memory,
Ctrl-C during long calls, NumPy's API capsule under a pending KeyboardInterrupt, and tampered
snapshots."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from auv_gym import _core
from auv_gym.config import build_config

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_child(code: str, *, mem_limit_gib: float | None = None,
              timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """Runs `code` in a fresh interpreter (the worktree's package), optionally with its
    address space limited (RLIMIT_AS) so that an allocation that does not fit fails."""

    def limit() -> None:  # pragma: no cover - runs in the child
        if mem_limit_gib is not None:
            import resource

            n = int(mem_limit_gib * 2**30)
            resource.setrlimit(resource.RLIMIT_AS, (n, n))

    env = dict(os.environ, PYTHONPATH=REPO + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout, preexec_fn=limit, env=env, cwd=REPO, check=False)


def expect_error(body: str, exc: str, *, mem_limit_gib: float | None = 4.0) -> str:
    """Runs `body` in a child; asserts it raised `exc` (not a crash, not a signal) and
    returns the message."""
    code = f"""
import sys
try:
{textwrap.indent(textwrap.dedent(body), "    ")}
except {exc} as e:
    print("RAISED", type(e).__name__, str(e))
    sys.exit(0)
print("NO ERROR")
sys.exit(3)
"""
    r = run_child(code, mem_limit_gib=mem_limit_gib)
    assert r.returncode == 0, f"exit {r.returncode} (negative: killed by a signal)\n{r.stdout}\n{r.stderr[-3000:]}"
    assert "RAISED" in r.stdout, r.stdout
    assert "PanicException" not in r.stderr
    return r.stdout.split("RAISED", 1)[1].strip()


# --- item 1: sizes a user sets --------------------------------------------------------------


@pytest.mark.slow
def test_a_vector_env_too_large_for_memory_raises_memory_error_naming_the_size() -> None:
    msg = expect_error("""
        import gymnasium, auv_gym
        gymnasium.make_vec("auv_gym/RandomTrackingDR-v1", num_envs=2**24, vectorization_mode="vector_entry_point")
    """, "MemoryError")
    assert "16777216" in msg, msg


def test_kernel_of_2_24_randomised_envs_raises_memory_error_naming_num_envs() -> None:
    msg = expect_error("""
        import json
        from auv_gym import _core
        import gymnasium, auv_gym
        env = gymnasium.make("auv_gym/RandomTrackingDR-v1")
        cfg = env.unwrapped.config
        _core.Kernel(cfg, 2**24, "disabled", None)
    """, "MemoryError")
    assert "num_envs = 16777216" in msg, msg


def test_evaluate_baseline_with_1e9_episodes_raises_before_any_work() -> None:
    msg = expect_error("""
        import gymnasium, auv_gym
        from auv_gym.controllers import controller_params
        v = gymnasium.make_vec("auv_gym/Tracking-v0", num_envs=2, vectorization_mode="vector_entry_point")
        v.unwrapped.evaluate_baseline(controller_params("nftsm", "paper_case1"), episodes_per_env=10**9)
    """, "MemoryError")
    assert "episodes_per_env = 1000000000" in msg, msg


def test_evaluate_baseline_episodes_beyond_u32_is_a_value_error() -> None:
    import gymnasium

    import auv_gym  # noqa: F401
    from auv_gym.controllers import controller_params

    v = gymnasium.make_vec("auv_gym/Tracking-v0", num_envs=1, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="episodes_per_env = 4294967296"):
        v.unwrapped.evaluate_baseline(controller_params("nftsm", "paper_case1"), episodes_per_env=2**32)
    v.close()


def test_simulate_with_1e8_recorded_steps_raises_value_error_naming_the_size() -> None:
    msg = expect_error("""
        import auv_gym.controllers as c
        c.simulate(dt_s=1e-5, horizon_s=1000)
    """, "ValueError")
    assert "record_every" in msg and "100000001 samples" in msg, msg


def test_benchmark_episodes_are_bounded_before_anything_runs() -> None:
    from auv_gym.benchmark import MAX_EPISODES, run_benchmark

    for bad in (3_000_000, MAX_EPISODES + 1, 0):
        with pytest.raises(ValueError, match=rf"invalid episodes = {bad}: must be an integer in \[1, {MAX_EPISODES}\]"):
            run_benchmark(["nftsm"], episodes=bad, progress=False)


# --- item 2: Ctrl-C -------------------------------------------------------------------------


INTERRUPT = """
import os, signal, sys, threading, time
{setup}
t0 = [0.0]
def fire():
    t0[0] = time.perf_counter()
    os.kill(os.getpid(), signal.SIGINT)
threading.Timer(0.5, fire).start()
start = time.perf_counter()
try:
    {call}
    print("FINISHED", time.perf_counter() - start)
except KeyboardInterrupt:
    print("INTERRUPTED", time.perf_counter() - t0[0])
"""


def interrupted_after(setup: str, call: str) -> float:
    r = run_child(INTERRUPT.format(setup=textwrap.dedent(setup), call=call), timeout=300)
    assert r.returncode == 0, f"exit {r.returncode}\n{r.stdout}\n{r.stderr[-3000:]}"
    assert "PanicException" not in r.stderr, r.stderr
    assert "INTERRUPTED" in r.stdout, r.stdout + r.stderr[-2000:]
    return float(r.stdout.split("INTERRUPTED", 1)[1].split()[0])


@pytest.mark.slow
def test_ctrl_c_interrupts_a_long_evaluate_baseline_promptly() -> None:
    # 10 episodes of 400,000 steps (a 96 MB record): seconds of work; the signal comes after 0.5 s
    dt = interrupted_after("""
        import gymnasium, auv_gym
        from auv_gym.controllers import controller_params
        v = gymnasium.make_vec("auv_gym/Tracking-v0", num_envs=1, vectorization_mode="vector_entry_point",
                               horizon_s=2e4)
        p = controller_params("nftsm", "paper_case1")
    """, "v.unwrapped.evaluate_baseline(p, episodes_per_env=10)")
    # checks run every 20 ms; the margin is for a loaded CI machine
    assert dt < 1.0, dt


@pytest.mark.slow
def test_ctrl_c_interrupts_a_long_evaluate_baseline_on_two_threads_promptly() -> None:
    # 192 sub-envs on two threads: the calling thread's part (64) ends before the worker's
    # (128); it checks for signals for the whole call, not only during its own part (the
    # Rust test `the_calling_thread_keeps_checking_for_an_interrupt_after_its_own_part`
    # forces that order). 40 episodes of up to 600 steps with domain randomisation (a 110 MB
    # record): seconds of work
    dt = interrupted_after("""
        import gymnasium, auv_gym
        from auv_gym.controllers import controller_params
        v = gymnasium.make_vec("auv_gym/RandomTrackingDR-v1", num_envs=192, vectorization_mode="vector_entry_point",
                               num_threads=2)
        assert v.unwrapped.num_threads == 2
        p = controller_params("nftsm", "paper_case1")
    """, "v.unwrapped.evaluate_baseline(p, episodes_per_env=40)")
    assert dt < 1.0, dt


@pytest.mark.slow
def test_ctrl_c_interrupts_a_long_simulate_promptly() -> None:
    dt = interrupted_after("import auv_gym.controllers as c",
                           "c.simulate(dt_s=1e-4, horizon_s=1e4, record_every=100)")
    assert dt < 1.0, dt


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["next_step", "disabled"])
def test_ctrl_c_during_a_long_vector_step_is_raised_after_it_and_leaves_the_batch_consistent(mode: str) -> None:
    # one step of 2**17 sub-envs on one thread takes tens of ms; the signal comes 5 ms into it
    r = run_child(f"""
        import os, signal, threading, time
        import numpy as np, gymnasium, auv_gym
        from gymnasium import error
        n = 2**17
        v = gymnasium.make_vec("auv_gym/Tracking-v1", num_envs=n, vectorization_mode="vector_entry_point",
                               num_threads=1, autoreset_mode="{mode}")
        v.reset()
        a = np.zeros((n, 2), np.float32)
        v.step(a)
        t0 = time.perf_counter()
        t2 = v.step(a)[4]["t"]
        step_s = time.perf_counter() - t0

        def fire():
            time.sleep(0.005)
            os.kill(os.getpid(), signal.SIGINT)

        threading.Thread(target=fire).start()
        where = "none"
        t0 = time.perf_counter()
        try:
            v.step(a)
            where = "after the step returned"
            time.sleep(5)
        except KeyboardInterrupt:
            where = "in step" if where == "none" else where
        dt = time.perf_counter() - t0
        assert where == "in step", where
        # raised when the step ended, not later (and not lost)
        assert dt < step_s + 1.0, (dt, step_s)
        if "{mode}" == "disabled":
            # which sub-envs ended in the lost step is unknown: a full reset is needed
            try:
                v.step(a)
                raise AssertionError("stepped after an interrupted DISABLED step")
            except error.ResetNeeded as e:
                assert "interrupted" in str(e), e
            v.reset()
            t = v.step(a)[4]["t"]
            assert np.all(t == t[0]) and np.isfinite(t).all(), t
        else:
            # every sub-env made the interrupted step: two more steps since t2
            t4 = v.step(a)[4]["t"]
            assert np.all(t4 == t4[0]), np.unique(t4)
            assert np.allclose(t4, 2 * t2), (t4[0], t2[0])
        print("OK", dt, step_s)
    """, timeout=300)
    assert r.returncode == 0, f"exit {r.returncode}\n{r.stdout}\n{r.stderr[-3000:]}"
    assert "OK" in r.stdout, r.stdout


def test_a_refused_disabled_step_needs_no_reset() -> None:
    # the kernel's refusal of bad actions must not be taken for an interrupted step
    import gymnasium
    import numpy as np

    import auv_gym  # noqa: F401

    v = gymnasium.make_vec("auv_gym/Tracking-v1", num_envs=2, vectorization_mode="vector_entry_point",
                           autoreset_mode="disabled")
    v.reset(seed=0)
    with pytest.raises(ValueError):
        v.step(np.full((2, 2), np.nan, np.float32))
    obs = v.step(np.zeros((2, 2), np.float32))[0]
    assert np.isfinite(obs).all()
    v.close()


def test_numpy_api_is_loaded_at_import_so_a_pending_interrupt_cannot_panic_later() -> None:
    # rust-numpy imports NumPy's multiarray module (for its C API capsule) on first use; a
    # KeyboardInterrupt raised during that import made it panic. Make that import fail after
    # auv_gym._core is loaded: the bindings must not need it any more.
    r = run_child("""
        import sys, json
        import numpy as np
        from auv_gym import _core
        from auv_gym.config import build_config
        for name in [m for m in sys.modules if m.endswith("multiarray")]:
            del sys.modules[name]

        class Interrupting:
            def find_spec(self, name, path=None, target=None):
                if name.endswith("multiarray"):
                    raise KeyboardInterrupt
                return None

        sys.meta_path.insert(0, Interrupting())
        k = _core.Kernel(build_config(), 2, "disabled", None)
        obs = np.zeros((2, int(k.obs_dim)), np.float32)
        rew, flags, info = np.zeros(2), np.zeros((4, 2), bool), np.zeros((6, 2))
        k.reset_all_cols(None, obs, rew, flags, info)
        k.step_cols(np.zeros((2, 2), np.float32), obs, rew, flags, info)
        out = k.step_fresh(np.zeros((2, 2)))
        assert np.isfinite(out[0]).all()
        print("OK")
    """)
    assert r.returncode == 0 and "OK" in r.stdout, r.stdout + r.stderr[-3000:]


def test_actions_that_alias_an_output_array_are_a_value_error_not_a_panic() -> None:
    n = 3
    k = _kernel({}, n)
    obs = np.zeros((n, int(k.obs_dim)), np.float32)
    rew, flags, info = np.zeros(n), np.zeros((4, n), bool), np.zeros((6, n))
    k.reset_all_cols(None, obs, rew, flags, info)
    # a view of the observation buffer (what `step(obs[:, :2])` on a copy=False env passes)
    with pytest.raises(ValueError, match="actions share memory with an output array"):
        k.step_cols(obs[:, :2], obs, rew, flags, info)
    k.step_cols(np.array(obs[:, :2]), obs, rew, flags, info)
    assert np.isfinite(obs).all()


# --- item 6: tampered snapshots -------------------------------------------------------------


def _leaves(obj: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[tuple[Any, ...], Any]]:
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, (*path, i))
    else:
        yield path, obj


def _set(obj: Any, path: tuple[Any, ...], value: Any) -> None:
    for k in path[:-1]:
        obj = obj[k]
    obj[path[-1]] = value


MUTATIONS: list[Any] = [math.nan, math.inf, -math.inf, 1e308, -1e308, -1.0, 1e6, 2**32 - 1, 2**32, 2**64 - 1, -(2**63)]


def _kernel(kwargs: dict[str, Any], n: int) -> Any:
    return _core.Kernel(build_config(**kwargs), n, "next_step", None)


def _rollout_is_sound(k: Any, n: int, steps: int) -> None:
    """Steps `k` with random actions: every output finite, and each env's episode ends within
    its horizon (counters cannot run past it or wrap)."""
    od = int(k.obs_dim)
    obs = np.zeros((n, od), np.float32)
    rew, flags, info = np.zeros(n), np.zeros((4, n), bool), np.zeros((6, n))
    rng = np.random.default_rng(0)
    ended = np.zeros(n, bool)
    for _ in range(steps):
        k.step_cols(rng.uniform(-1, 1, (n, 2)).astype(np.float32), obs, rew, flags, info)
        assert np.isfinite(obs).all() and np.isfinite(rew).all() and np.isfinite(info).all()
        ended |= flags[0] | flags[1]
    assert ended.all(), "an episode did not end within its horizon"


@pytest.mark.parametrize("kwargs", [{}, {"randomization": "dr"}], ids=["v0", "dr"])
def test_every_tampered_snapshot_field_is_rejected_or_gives_a_sound_rollout(kwargs: dict[str, Any]) -> None:
    n = 2
    k = _kernel(kwargs, n)
    od = int(k.obs_dim)
    obs = np.zeros((n, od), np.float32)
    rew, flags, info = np.zeros(n), np.zeros((4, n), bool), np.zeros((6, n))
    k.reset_all_cols([1, 2], obs, rew, flags, info)
    for _ in range(5):
        k.step_cols(np.full((n, 2), 0.3, np.float32), obs, rew, flags, info)
    good = json.loads(k.snapshot_json())
    leaves = [(p, v) for p, v in _leaves(good) if isinstance(v, (int, float)) and not isinstance(v, bool)
              and p[0] != "rng" and "rng" not in str(p[-2:])]
    assert len(leaves) > 20
    rejected = accepted = 0
    horizon = int(k.max_steps)
    for j, (path, _) in enumerate(leaves):
        for value in MUTATIONS[j % 3::3] if len(leaves) > 200 else MUTATIONS:
            s = json.loads(json.dumps(good))
            _set(s, path, value)
            before = k.snapshot_json()
            try:
                k.restore_json(json.dumps(s))
            except (ValueError, TypeError) as e:
                rejected += 1
                assert k.snapshot_json() == before, f"a rejected restore changed the kernel ({path} = {value}: {e})"
                continue
            accepted += 1
            _rollout_is_sound(k, n, horizon + 2)
            k.restore_json(json.dumps(good))
    assert rejected > 0 and accepted > 0
    # the ones the audit found
    for path, value, field in [(("prev_a_u", 0), 1e308, "snapshot.prev_a_u[0]"),
                               (("steps", 1), 2**32 - 1, "snapshot.steps[1]"),
                               (("u", 0), 1e308, "snapshot.u[0]")]:
        s = json.loads(json.dumps(good))
        _set(s, path, value)
        with pytest.raises(ValueError, match="invalid " + re.escape(field) + " = "):
            k.restore_json(json.dumps(s))
