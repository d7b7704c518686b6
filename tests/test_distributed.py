"""The Ray backend of bench and robustness: chunks merge back bit for bit, and runs on a real
two-node Ray cluster (``ray.cluster_utils.Cluster``, head + one worker of 1 CPU each, on
127.0.0.1) are bit-identical to local runs, use both nodes and survive the loss of the worker."""

from __future__ import annotations

import json
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from auv_gym.benchmark import get_suite, load_policy, run_benchmark
from auv_gym.benchmark.policies import PolicySpec
from auv_gym.benchmark.runner import run_scenario
from auv_gym.cli import main
from auv_gym.distributed.chunks import chunk_bounds, merge_chunks, run_chunk
from auv_gym.robustness import parse_factor, sweep

SCENARIOS = ["random_calm", "circle_calm", "lemniscate_disturbed"]


def _same_run(a, b) -> bool:
    return (a.seeds == b.seeds and np.array_equal(a.score_error_m, b.score_error_m)
            and np.array_equal(a.errors, b.errors, equal_nan=True) and np.array_equal(a.path, b.path)
            and json.dumps([m.to_dict() for m in a.metrics]) == json.dumps([m.to_dict() for m in b.metrics]))


@pytest.mark.parametrize("policy", ["nftsm", "ntsmc-paper", "random", "zero"])
def test_chunks_of_episodes_merge_into_the_full_run_bit_for_bit(policy) -> None:
    spec = load_policy(policy)
    for scen in get_suite("v0", SCENARIOS):
        full = run_scenario(scen, spec, 5)
        bounds = chunk_bounds(spec, 5, 2)
        assert bounds == [(0, 2), (2, 4), (4, 5)]
        assert _same_run(merge_chunks([run_chunk(scen, spec, 5, a, b) for a, b in bounds]), full)


def test_random_policy_chunks_see_the_full_batch_draws() -> None:
    # without the full-width wrapper a chunk's rows would get the first rows' draws: the
    # check has teeth only if those differ from the full run
    spec = load_policy("random")
    scen = get_suite("v0", ["random_calm"])[0]
    naive = PolicySpec("random", lambda c, s: spec.build(c, scen.seed_base), "python")
    from dataclasses import replace

    sub = run_scenario(replace(scen, seed_base=scen.seed_base + 2, episodes=2), naive, 2)
    full = run_scenario(scen, spec, 4)
    assert not np.array_equal(sub.score_error_m, full.score_error_m[2:4])
    assert np.array_equal(run_chunk(scen, spec, 4, 2, 4).score_error_m, full.score_error_m[2:4])


def test_other_policies_run_as_one_chunk() -> None:
    spec = PolicySpec("net", lambda c, s: None, "sb3")  # type: ignore[arg-type,return-value]
    assert chunk_bounds(spec, 9, 2) == [(0, 9)]
    with pytest.raises(ValueError, match="episodes_per_task"):
        chunk_bounds(load_policy("nftsm"), 9, 0)
    with pytest.raises(ValueError, match="cannot be split"):
        run_chunk(get_suite("v0", ["random_calm"])[0], spec, 4, 0, 2)


@pytest.mark.parametrize("agent", ["ppo_v3_seed0", "sac_v3_seed0"])
def test_an_agent_on_the_portable_inference_splits_into_chunks_bit_for_bit(agent) -> None:
    # suite v2 evaluates the network row by row (auv_gym._core.Mlp), so an agent's scenario
    # splits into chunks of episodes like a controller's; through torch (suite v1) it does not
    pytest.importorskip("stable_baselines3")
    spec = load_policy(agent)
    assert spec.kind == "sb3" and spec.rows_independent("portable") and not spec.rows_independent("torch")
    scen, = get_suite("v2", ["random_disturbed"])
    full = run_scenario(scen, spec, 5)
    bounds = chunk_bounds(spec, 5, 2, scen.agent_inference)
    assert bounds == [(0, 2), (2, 4), (4, 5)]
    assert _same_run(merge_chunks([run_chunk(scen, spec, 5, a, b) for a, b in bounds]), full)
    v1, = get_suite("v1", ["random_disturbed"])
    assert chunk_bounds(spec, 5, 2, v1.agent_inference) == [(0, 5)]
    with pytest.raises(ValueError, match="cannot be split"):
        run_chunk(v1, spec, 5, 0, 2)


def test_backend_ray_without_ray_says_what_to_install(monkeypatch, capsys) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    rc = main(["robustness", "--factor", "disturbance=0,1", "--episodes", "1", "--no-plots", "--no-progress",
               "--backend", "ray", "--out", "unused"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1
    assert "pip install" in err and "auv-gym[ray]" in err


def test_ray_address_without_ray_backend_is_an_error(capsys) -> None:
    rc = main(["bench", "--policy", "zero", "--scenarios", "paper_line", "--no-plots", "--no-progress",
               "--ray-address", "127.0.0.1:6379", "--out", "unused"])
    assert rc == 2
    assert "--ray-address" in capsys.readouterr().err


# --- a real two-node cluster -----------------------------------------------------------------

ray = pytest.importorskip("ray")


@pytest.mark.timeout(180)
def test_a_stale_ray_record_does_not_hang_the_default_address(tmp_path, capsys) -> None:
    # a head that died without cleaning up leaves its address in Ray's temp folder; ray.init()
    # would retry it forever. The default --ray-address checks it and starts a fresh instance.
    import socket

    from ray._common.utils import reset_ray_address
    from ray._private.utils import get_ray_address_file, write_ray_address

    from auv_gym.distributed.ray_backend import pin_loopback

    before = os.environ.get("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER")
    pin_loopback()
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]  # nothing listens there once closed
    # the dead head's folder (on a machine where Ray never ran, this is the first test to need it)
    os.makedirs(os.path.dirname(get_ray_address_file(None)), exist_ok=True)
    write_ray_address(f"127.0.0.1:{port}")
    args = ["robustness", "--factor", "disturbance=0,1", "--policy", "random", "--episodes", "2", "--no-plots",
            "--no-progress"]
    try:
        assert main([*args, "--out", str(tmp_path / "ray"), "--backend", "ray"]) == 0
    finally:
        reset_ray_address()
        if before is None:
            os.environ.pop("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", None)
    assert not ray.is_initialized()  # the instance the command started is stopped
    assert main([*args, "--out", str(tmp_path / "local")]) == 0
    capsys.readouterr()
    assert (tmp_path / "ray" / "robustness.json").read_bytes() == (tmp_path / "local" / "robustness.json").read_bytes()


@pytest.fixture(scope="module")
def cluster():
    from ray.cluster_utils import Cluster

    from auv_gym.distributed.ray_backend import pin_loopback

    before = os.environ.get("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER")
    pin_loopback()  # every node and the driver on 127.0.0.1
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "node_ip_address": "127.0.0.1",
                                                      "include_dashboard": False})
    worker = c.add_node(num_cpus=1, node_ip_address="127.0.0.1")
    c.wait_for_nodes()
    ray.init(address=c.address, log_to_driver=False)
    try:
        _warm_one_worker_per_node()
        yield c, worker
    finally:
        ray.shutdown()
        c.shutdown()
        if before is None:
            os.environ.pop("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", None)


def _warm_one_worker_per_node() -> None:
    # Ray reuses a granted worker lease for the queued tasks of the same kind. A node whose
    # first worker process is still starting (and importing auv_gym) on a loaded machine can
    # then see no task at all: the head's worker drains the queue first (seen once in CI). Start
    # and import in one worker per node up front, as `auv-gym` scaling's measurement does.
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    def where() -> str:
        import auv_gym.benchmark  # noqa: F401

        return str(ray.get_runtime_context().get_node_id())

    nodes = sorted(n["NodeID"] for n in ray.nodes() if n["Alive"])
    remote = ray.remote(num_cpus=1)(where)
    got = ray.get([remote.options(scheduling_strategy=NodeAffinitySchedulingStrategy(n, soft=False)).remote()
                   for n in nodes])
    assert got == nodes


def _backend(per_task: int = 1):
    from auv_gym.distributed.ray_backend import RayBackend

    return RayBackend(episodes_per_task=per_task)


def _node_ids(c) -> set[str]:
    return {n["NodeID"] for n in ray.nodes() if n["Alive"]}


def test_bench_on_two_nodes_is_bit_identical_to_local(cluster) -> None:
    policies = ["nftsm", "ntsmc", "random", "zero"]
    local = run_benchmark(policies, scenarios=SCENARIOS, episodes=4, progress=False)
    with _backend(per_task=1) as b:
        dist = run_benchmark(policies, scenarios=SCENARIOS, episodes=4, progress=False, backend=b)
    assert dist.to_json() == local.to_json()
    assert len(b.tasks) == len(policies) * len(SCENARIOS) * 4
    assert {t.node_id for t in b.tasks} == _node_ids(cluster[0])
    assert len(_node_ids(cluster[0])) == 2


def test_an_agent_s_scenarios_split_over_both_nodes_bit_identical_to_local(cluster) -> None:
    # suite v2's portable inference: the agent's episodes run in chunks, like the controllers'
    pytest.importorskip("stable_baselines3")
    scenarios = ["random_calm", "circle_disturbed"]
    local = run_benchmark(["ppo_v3_seed0"], scenarios=scenarios, episodes=4, progress=False)
    with _backend(per_task=2) as b:
        dist = run_benchmark(["ppo_v3_seed0"], scenarios=scenarios, episodes=4, progress=False, backend=b)
    assert dist.to_json() == local.to_json()
    chunks: dict[object, list[tuple[int, int]]] = {}
    for t in b.tasks:
        chunks.setdefault(t.key, []).append((t.start, t.stop))
    assert len(chunks) >= len(scenarios)
    assert all(sorted(c) == [(0, 2), (2, 4)] for c in chunks.values()), chunks


def test_robustness_on_two_nodes_is_bit_identical_to_local(cluster, tmp_path, capsys) -> None:
    args = ["robustness", "--factor", "disturbance=0:1.5:3", "--factor", "noise_scale=0,1", "--policy", "ntsmc",
            "--policy", "random", "--episodes", "3", "--no-plots", "--no-progress"]
    assert main([*args, "--out", str(tmp_path / "local")]) == 0
    assert main([*args, "--out", str(tmp_path / "ray"), "--backend", "ray", "--episodes-per-task", "2",
                 "--ray-address", cluster[0].address]) == 0
    capsys.readouterr()
    for f in ("robustness.json", "robustness.csv", "robustness.md"):
        assert (tmp_path / "ray" / f).read_bytes() == (tmp_path / "local" / f).read_bytes()
    assert ray.is_initialized()  # the command joined the test's instance and left it running


def test_a_policy_that_cannot_load_on_a_worker_is_one_error_line(cluster) -> None:
    from auv_gym.distributed.ray_backend import DistributedError

    driver = os.getpid()

    def build(config, seed):
        if os.getpid() != driver:
            raise FileNotFoundError("agent/model.zip: no such file on this node")
        return load_policy("zero").build(config, seed)

    spec = PolicySpec("agent", build, "sb3")
    t0 = time.perf_counter()
    with pytest.raises(DistributedError) as e, _backend() as b:
        run_benchmark([spec], scenarios=SCENARIOS, episodes=2, progress=False, backend=b)
    assert time.perf_counter() - t0 < 60
    msg = str(e.value)
    assert "\n" not in msg
    assert "agent" in msg and "no such file on this node" in msg


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_and_bench_scores_its_best_agent(cluster, tmp_path, capsys) -> None:
    import signal
    import subprocess

    from auv_gym.distributed.sweep import example_path

    f = tmp_path / "tiny.toml"
    f.write_text(example_path("tiny").read_text().replace("timesteps = 256", "timesteps = 1280"))
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "auv_gym.cli", "sweep", str(f), "--out", str(out), "--no-plots",
           "--ray-address", cluster[0].address]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[1]),
                                                        os.environ.get("PYTHONPATH", "")])}
    first = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    def registered() -> bool:
        # Tune's driver deletes a trial's older checkpoint (num_to_keep = 1) when it registers the
        # newer one, so a trial folder whose first checkpoint is gone and a later one is there has
        # a checkpoint the driver knows of and saves in the experiment state on the interrupt. A
        # checkpoint folder alone may be one the driver has not processed yet: a trial interrupted
        # then restarts from scratch (this raced once in CI).
        for trial in out.glob("tiny/trial_*"):
            names = {p.name for p in trial.glob("checkpoint_*")}
            if names and "checkpoint_000000" not in names:
                return True
        return False

    deadline = time.monotonic() + 240
    while not registered() and time.monotonic() < deadline and first.poll() is None:
        time.sleep(0.1)
    assert first.poll() is None, first.communicate()[0][-2000:]
    first.send_signal(signal.SIGINT)
    log1 = first.communicate(timeout=180)[0]
    assert first.returncode != 0, log1[-2000:]
    assert "run the same command again to resume" in log1
    assert not (out / "best").exists()
    second = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, (second.stdout + second.stderr)[-3000:]
    summary = json.loads((out / "results.json").read_text())
    assert summary["resumed"] is True
    assert len(summary["rows"]) == 2
    assert all(r["timesteps"] == 1280 for r in summary["rows"])
    assert any(r["resumed"] for r in summary["rows"])  # a trial went on from its checkpoint
    best = out / "best"
    assert {p.name for p in best.iterdir()} >= {"model.zip", "vecnormalize.pkl", "run.json", "evaluations.csv"}
    evals = (best / "evaluations.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in evals] == [128 * k for k in range(1, 11)]
    # the trials start from the default training config (version 2), which evaluates on the
    # validation suite
    assert main(["bench", "--policy", str(best / "model.zip"), "--suite", "v0-validation",
                 "--scenarios", "circle_calm", "--episodes", "1",
                 "--no-plots", "--no-progress", "--out", str(tmp_path / "bench")]) == 0
    capsys.readouterr()
    res = json.loads((tmp_path / "bench" / "results.json").read_text())
    assert res["scores"]["best"]["suite_score"] == pytest.approx(float(evals[-1].split(",")[1]), abs=1e-6)


@pytest.mark.slow
def test_a_sac_trial_checkpoints_its_replay_buffer_and_best_leaves_it_out(cluster, tmp_path) -> None:
    from stable_baselines3.common.save_util import load_from_pkl

    from auv_gym.distributed.sweep import REPLAY_BUFFER, run_sweep

    f = tmp_path / "sac.toml"
    f.write_text('name = "sac_tiny"\nalgo = "sac"\nenv = "auv_gym/RandomTracking-v1"\nseeds = [0]\n'
                 'timesteps = 256\ncpus_per_trial = 1\n[grid]\nlearning_rate = [1e-3]\n[vec]\nn_envs = 2\n'
                 '[hyperparameters]\nbuffer_size = 1000\nlearning_starts = 64\nbatch_size = 32\n'
                 'net_arch = [16, 16]\n[eval]\nevery_steps = 128\nepisodes = 1\nscenarios = ["circle_calm"]\n')
    summary = run_sweep(f, tmp_path / "sweep", address=cluster[0].address, progress=False, plots=False)
    (row,) = summary["rows"]
    assert row["timesteps"] == 256
    # the trial's newest checkpoint holds the buffer a resumed trial goes on with: 128 vector
    # steps of 2 envs
    (ck,) = (tmp_path / "sweep" / "sac_tiny").glob("trial_*/checkpoint_*")
    assert load_from_pkl(ck / REPLAY_BUFFER).size() == 128
    best = tmp_path / "sweep" / "best"
    assert (best / "model.zip").is_file() and not (best / REPLAY_BUFFER).exists()


@pytest.mark.slow
def test_losing_the_worker_node_mid_run_gives_the_same_results(cluster) -> None:
    c, worker = cluster
    factors = [parse_factor("disturbance=0:1.5:4"), parse_factor("noise_scale=0,1")]
    policies = ["ntsmc", "random"]
    # 12 episodes per point, one per task: the baselines' episodes run in one Rust call each
    # (Kernel.rollout_baseline), so it takes this many tasks for the run to outlast the node
    local = sweep(policies, factors, episodes=12, progress=False)
    worker_id = worker.node_id
    b = _backend(per_task=1)
    out: dict = {}

    def run() -> None:
        try:
            out["study"] = sweep(policies, factors, episodes=12, progress=False, backend=b)
        except BaseException as e:  # pragma: no cover - reported below
            out["error"] = e

    th = threading.Thread(target=run)
    th.start()
    deadline = time.monotonic() + 120
    while not any(t.node_id == worker_id for t in b.tasks) and time.monotonic() < deadline:
        time.sleep(0.02)
    done_before = len(b.tasks)
    c.remove_node(worker, allow_graceful=False)
    th.join(timeout=300)
    assert not th.is_alive()
    assert "error" not in out, out.get("error")
    total = 8 * 3 * 12  # 8 grid points (the nominal one among them) x (reference + 2 policies) x 12 episodes
    assert len(b.tasks) == total > done_before  # the run went on after the node was lost
    assert any(t.node_id == worker_id for t in b.tasks[:done_before])
    assert json.dumps(out["study"]) == json.dumps(local)
    # give the module's cluster its worker back for any later test
    c.add_node(num_cpus=1, node_ip_address="127.0.0.1")
