"""Measures how a robustness grid scales from one to two Ray worker nodes on this machine
(the figure in docs/scaling.md): ``python -m auv_gym.distributed.scaling [--episodes 1024 --episodes-per-task 256]``.

In one run it starts a ``ray.cluster_utils.Cluster`` on 127.0.0.1 with a head of 1 CPU, times
the grid on it (one worker), adds a second node of 1 CPU, times the same grid again (two
workers), checks both results equal the local backend's, and measures the overhead per task:
the driver's round trip of one chunk task (submit to result, one task in flight) minus the
compute time measured inside the task. Prints JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from typing import Any


def _stats(xs: list[float]) -> dict[str, float]:
    q = statistics.quantiles(xs, n=4) if len(xs) >= 2 else [xs[0]] * 3
    return {"median": statistics.median(xs), "q1": q[0], "q3": q[2], "min": min(xs), "max": max(xs), "n": len(xs)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--factor", default="disturbance=0:1.5:6")
    ap.add_argument("--policy", action="append", default=None)
    ap.add_argument("--episodes", type=int, default=1024)
    ap.add_argument("--episodes-per-task", type=int, default=256)
    ap.add_argument("--overhead-tasks", type=int, default=20)
    args = ap.parse_args(argv)
    policies = args.policy or ["ntsmc", "nftsm-paper"]

    from auv_gym.distributed import require_ray

    ray = require_ray()
    from ray.cluster_utils import Cluster

    from auv_gym.benchmark import DEFAULT_SUITE, get_suite, load_policy
    from auv_gym.distributed.ray_backend import RayBackend, _task, pin_loopback
    from auv_gym.robustness import parse_factor, sweep

    factors = [parse_factor(args.factor)]
    t0 = time.perf_counter()
    local = sweep(policies, factors, episodes=args.episodes, progress=False)
    t_local = time.perf_counter() - t0
    pin_loopback()
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "node_ip_address": "127.0.0.1",
                                                      "include_dashboard": False})
    out: dict[str, Any] = {"grid": args.factor, "policies": policies, "episodes": args.episodes,
                           "episodes_per_task": args.episodes_per_task, "local_s": t_local}
    try:
        ray.init(address=c.address, log_to_driver=False)
        warm = ray.remote(num_cpus=1)(lambda: ray.get_runtime_context().get_node_id())
        timings = {}
        for workers in (1, 2):
            if workers == 2:
                c.add_node(num_cpus=1, node_ip_address="127.0.0.1")
                c.wait_for_nodes()
            # start (and import auv_gym in) one worker process per node before timing
            b0 = RayBackend(episodes_per_task=args.episodes_per_task)
            sweep(policies, [parse_factor(args.factor.split("=")[0] + "=0")], episodes=2, progress=False, backend=b0)
            ray.get([warm.remote() for _ in range(4)])
            b = RayBackend(episodes_per_task=args.episodes_per_task)
            t0 = time.perf_counter()
            study = sweep(policies, factors, episodes=args.episodes, progress=False, backend=b)
            timings[workers] = time.perf_counter() - t0
            if json.dumps(study) != json.dumps(local):
                raise SystemExit(f"results on {workers} worker(s) differ from the local backend's")
            out[f"workers_{workers}"] = {"wall_s": timings[workers], "tasks": len(b.tasks),
                                         "nodes": len({t.node_id for t in b.tasks}),
                                         "task_compute_s": _stats([t.compute_s for t in b.tasks])}
        out["speedup_2_over_1"] = timings[1] / timings[2]
        # overhead per task: round trip of one chunk task minus its compute time, one at a time
        remote = ray.remote(_task).options(num_cpus=1)
        scen = get_suite(DEFAULT_SUITE, ["random_calm"])[0]
        spec = load_policy("ntsmc")
        over, rtt = [], []
        k = args.episodes_per_task
        for i in range(args.overhead_tasks):
            a = (i % 4) * k
            t0 = time.perf_counter()
            _, _, compute = ray.get(remote.remote(scen, spec, 4 * k, a, a + k))
            r = time.perf_counter() - t0
            rtt.append(r)
            over.append(r - compute)
        out["overhead_per_task_s"] = _stats(over[2:])  # the first two start caches
        out["round_trip_per_task_s"] = _stats(rtt[2:])
        out["load_average_1min"] = os.getloadavg()[0]
        out["cpus"] = os.cpu_count()
    finally:
        ray.shutdown()
        c.shutdown()  # type: ignore[no-untyped-call]
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
