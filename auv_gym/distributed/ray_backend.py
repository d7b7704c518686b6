"""The Ray backend of ``auv-gym bench`` and ``auv-gym robustness``.

The work is split into Ray tasks, one per policy × scenario (or grid point) × chunk of
episodes (see :mod:`auv_gym.distributed.chunks` for which policies split into chunks). Each
task returns the per-episode data of its chunk; the driver merges the chunks in episode order
and does every aggregation (means, bootstrap CIs, scores) itself, on the same ordered data as a
local run, so the results are bit-identical to ``--backend local`` on any number of nodes.

A task that dies with its worker or node is retried (``max_retries``); an exception raised
inside a task (a policy that cannot be loaded there, bad actions) is not retried: it cancels
the rest and comes back as one :class:`DistributedError` line.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Hashable, Sequence
from typing import Any

from auv_gym.benchmark.policies import PolicySpec
from auv_gym.benchmark.runner import ScenarioRun
from auv_gym.benchmark.suite import Scenario
from auv_gym.distributed import require_ray
from auv_gym.distributed.chunks import chunk_bounds, merge_chunks, run_chunk

__all__ = ["DistributedError", "RayBackend", "TaskRecord", "init_ray"]

#: loopback: a Ray instance started here listens on this machine only
LOCAL_IP = "127.0.0.1"


class DistributedError(ValueError):
    """A Ray task failed for good (one line; a ``ValueError`` so the commands report it as such)."""


#: Ray's switch for multi-node clusters; "0" keeps every address of a local instance on loopback
_CLUSTER_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"


def _is_loopback(address: str | None) -> bool:
    if address is None or address == "auto":
        return True
    host = address.rsplit(":", 1)[0].strip("[]") if ":" in address else address
    return host in ("localhost", "::1") or host.startswith("127.")


def pin_loopback() -> None:
    """Keeps a Ray instance on this machine's loopback. Ray replaces ``127.0.0.1`` in an address
    by the machine's outward IP (so that other machines could join) unless its multi-node
    switch is off: this turns it off (the environment variable, which the Ray processes started
    from here inherit, and the constant Ray read from it at import) unless the user set it."""
    os.environ.setdefault(_CLUSTER_ENV, "0")
    if os.environ[_CLUSTER_ENV] == "0":
        from ray._private import ray_constants

        ray_constants.ENABLE_RAY_CLUSTER = False


def init_ray(address: str | None = None, num_cpus: int | None = None) -> bool:
    """Connects to Ray: ``address`` if given (``ray.init(address=...)``), else a running local
    instance (``address="auto"``), else starts one bound to 127.0.0.1 without the dashboard. A
    loopback or automatic address stays on loopback (:func:`pin_loopback`). Returns whether this
    call started or joined a Ray instance (``False``: one was already initialised here)."""
    ray = require_ray()
    if ray.is_initialized():
        return False
    if _is_loopback(address):
        pin_loopback()
    common: dict[str, Any] = {"logging_level": logging.WARNING, "log_to_driver": False}
    if address is not None:
        try:
            ray.init(address=address, **common)
        except (ConnectionError, ValueError, RuntimeError) as e:
            raise DistributedError(f"cannot join the Ray cluster at --ray-address {address!r}: "
                                   f"{str(e).splitlines()[0] if str(e) else type(e).__name__}") from e
        return True
    running = _running_local_instance()
    if running is not None:
        ray.init(address=running, **common)
    else:
        ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, _node_ip_address=LOCAL_IP, **common)
    return True


def _running_local_instance() -> str | None:
    """The address ``ray.init(address="auto")`` would join (``RAY_ADDRESS``, else the instance
    recorded in Ray's temp folder or a running GCS process here) if something listens there.
    A stale record (a head that died without cleaning up) would make ``ray.init`` retry forever."""
    import socket

    from ray._private import services

    try:
        addr = services.canonicalize_bootstrap_address("auto")
    except (ConnectionError, ValueError):
        return None
    if not addr or ":" not in addr:
        return None
    host, _, port = addr.rpartition(":")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=1.0).close()
    except (OSError, ValueError):
        return None
    return str(addr)


def _task(scenario: Scenario, spec: PolicySpec, episodes: int | None, start: int, stop: int) -> tuple[
        ScenarioRun, str, float]:
    """One chunk on a worker: its runs, the node it ran on and its compute time [s]."""
    import ray

    t0 = time.perf_counter()
    run = run_chunk(scenario, spec, episodes, start, stop)
    return run, str(ray.get_runtime_context().get_node_id()), time.perf_counter() - t0


class TaskRecord:
    """What the driver knows of one finished task (for tests and the scaling measurement)."""

    __slots__ = ("compute_s", "key", "node_id", "start", "stop")

    def __init__(self, key: Hashable, start: int, stop: int, node_id: str, compute_s: float) -> None:
        self.key, self.start, self.stop, self.node_id, self.compute_s = key, start, stop, node_id, compute_s

    def __repr__(self) -> str:
        return f"TaskRecord({self.key!r}, [{self.start}, {self.stop}), node={self.node_id[:8]}, {self.compute_s:.3f} s)"


def _one_line(e: BaseException) -> str:
    cause = getattr(e, "cause", None)
    err = cause if isinstance(cause, BaseException) else e
    text = str(err).strip().splitlines()
    # RayTaskError text starts with the remote traceback; its last line names the exception
    msg = text[-1] if text else type(err).__name__
    return msg if isinstance(err, ValueError | FileNotFoundError) else f"{type(err).__name__}: {msg}"


class RayBackend:
    """Runs scenario jobs as Ray tasks. Use as a context manager (or :meth:`start` /
    :meth:`close`): it connects on entry and shuts down a Ray instance it connected itself."""

    def __init__(self, address: str | None = None, episodes_per_task: int = 8, max_retries: int = 3,
                 num_cpus_per_task: float = 1.0) -> None:
        if not isinstance(episodes_per_task, int) or isinstance(episodes_per_task, bool) or episodes_per_task < 1:
            raise ValueError(f"invalid episodes_per_task = {episodes_per_task!r}: must be a positive integer")
        if not isinstance(max_retries, int) or max_retries < 0:
            raise ValueError(f"invalid max_retries = {max_retries!r}: must be an integer >= 0")
        self.address = address
        self.episodes_per_task = episodes_per_task
        self.max_retries = max_retries
        self.num_cpus_per_task = num_cpus_per_task
        #: every finished task, in completion order
        self.tasks: list[TaskRecord] = []
        self._owns = False

    def start(self) -> RayBackend:
        self._owns = init_ray(self.address)
        return self

    def close(self) -> None:
        if self._owns:
            require_ray().shutdown()
            self._owns = False

    def __enter__(self) -> RayBackend:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def run_scenarios(self, jobs: Sequence[tuple[Hashable, Scenario, PolicySpec]], episodes: int | None,
                      progress: bool = False, desc: str = "runs") -> dict[Hashable, ScenarioRun]:
        """``{key: run_scenario(scenario, spec, episodes)}`` for every job, computed by Ray tasks.

        Raises:
            DistributedError: a task raised (not retried) or failed more than ``max_retries`` times.
        """
        ray = require_ray()
        if not ray.is_initialized():
            self.start()
        remote = ray.remote(_task).options(num_cpus=self.num_cpus_per_task, max_retries=self.max_retries,
                                           retry_exceptions=False)
        pending: dict[Any, tuple[int, int, int, int]] = {}
        parts: list[dict[int, ScenarioRun]] = [{} for _ in jobs]
        n_chunks: list[int] = []
        for j, (_key, scen, spec) in enumerate(jobs):
            bounds = chunk_bounds(spec, len(scen.seeds(episodes)), self.episodes_per_task, scen.agent_inference)
            n_chunks.append(len(bounds))
            for c, (a, b) in enumerate(bounds):
                pending[remote.remote(scen, spec, episodes, a, b)] = (j, c, a, b)
        bar: Any = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(jobs), desc=desc, unit="run", leave=False)
        out: dict[Hashable, ScenarioRun] = {}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    j, c, a, b = pending.pop(ref)
                    key, scen, spec = jobs[j]
                    try:
                        run, node, compute_s = ray.get(ref)
                    except Exception as e:
                        raise DistributedError(
                            f"task {spec.name} / {scen.name} episodes [{a}, {b}) failed: {_one_line(e)}") from e
                    self.tasks.append(TaskRecord(key, a, b, node, compute_s))
                    parts[j][c] = run
                    if len(parts[j]) == n_chunks[j]:
                        out[key] = merge_chunks([parts[j][i] for i in range(n_chunks[j])])
                        if bar is not None:
                            bar.set_postfix_str(f"{spec.name} / {scen.name}")
                            bar.update(1)
        finally:
            for ref in pending:
                ray.cancel(ref)
            if bar is not None:
                bar.close()
        return {key: out[key] for key, _, _ in jobs}
