"""Two threads stepping one env at once (shared by the env and adapter thread tests)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np


def hammer_two_threads(step: Callable[[np.ndarray], Any], num_envs: int, seconds: float = 0.5) -> None:
    """Two threads call ``step`` with constant actions (0.25 and -0.75) for ``seconds``. Every
    refused call must say "two threads at once"; every call that goes through must return its
    own thread's action as the previous action in the observation (components 15-16); and the
    threads must have collided at least once (so the refusal was exercised)."""
    stop = threading.Event()
    clashes = [0, 0]
    bad: list[str] = []

    def worker(k: int, value: float) -> None:
        a = np.full((num_envs, 2), value, dtype=np.float32)
        while not stop.is_set():
            try:
                obs, *_ = step(a)
            except RuntimeError as e:
                if "two threads at once" not in str(e):
                    bad.append(repr(e))
                clashes[k] += 1
                continue
            if not np.all(obs[:, 15:17] == value):
                bad.append(f"thread {k} got another thread's action")

    threads = [threading.Thread(target=worker, args=(k, x)) for k, x in enumerate((0.25, -0.75))]
    for t in threads:
        t.start()
    stop.wait(seconds)
    stop.set()
    for t in threads:
        t.join()
    assert not bad, bad[:3]
    assert sum(clashes) > 0
