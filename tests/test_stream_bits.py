"""The committed bits of rollouts: the observation, reward and flag stream of each trained-on
env for fixed seeds and actions, hashed and held to the values of the build before the
throughput work of issue 16 (commit a52170c; task versions 4's and 5's from their first builds). A change
of any result bit of any task version (a reordering of floating-point operations, a different
stream layout, a flush) fails here; one that only moves memory (the layout of the per-env
state) does not."""

from __future__ import annotations

import hashlib
import platform

import numpy as np
import pytest

import auv_gym
from auv_gym.envs.vector import TrackingVectorEnv

#: sha256 (first 16 hex digits) of the stream of `_stream(env_id, n, threads, steps)`.
#: Recorded on Linux x86_64 (glibc): task versions 0 and 1 take the random reference, the start
#: and the randomisation from the platform's `std` transcendentals, and version 2 some
#: per-configuration constants (docs/configuration.md, `numerics`), so other platforms may differ.
GOLDEN: dict[tuple[str, int, int, int], str] = {
    ("auv_gym/PaperCircle-v1", 203, 1, 300): "61856e0a796bc70d",
    ("auv_gym/PaperCircle-v1", 1024, 2, 60): "b2563c6446bcd1d2",
    ("auv_gym/RandomTracking-v1", 203, 1, 300): "a3d768ffb6c18d4b",
    ("auv_gym/RandomTracking-v1", 1024, 2, 60): "03150d5846a8cfed",
    ("auv_gym/RandomTracking-v2", 203, 1, 300): "0bcd5b1a8f590486",
    ("auv_gym/RandomTracking-v2", 1024, 2, 60): "2185cd5a887af23b",
    ("auv_gym/RandomTrackingDR-v1", 203, 1, 300): "4e5b599690627a61",
    ("auv_gym/RandomTrackingDR-v1", 1024, 2, 60): "23364def7f820eda",
    ("auv_gym/RandomTrackingDR-v2", 203, 1, 300): "3a23fbed71937976",
    ("auv_gym/RandomTrackingDR-v2", 1024, 2, 60): "c4e0de8f5f9fb985",
    ("auv_gym/RandomTrackingDR-v0", 203, 1, 300): "3de61b96b3db8809",
    ("auv_gym/RandomTrackingDR-v0", 1024, 2, 60): "1cfda66a97c06714",
    # task version 4 (issue 16, the counter-based streams): held from its first build on
    ("auv_gym/RandomTrackingDR-v4", 203, 1, 300): "9a3f230ebc478606",
    ("auv_gym/RandomTrackingDR-v4", 1024, 2, 60): "96de89466f550c8b",
    # task version 5 (issue 16, the single-precision normals): held from its first build on
    ("auv_gym/RandomTrackingDR-v5", 203, 1, 300): "7c909c6b8fa633fa",
    ("auv_gym/RandomTrackingDR-v5", 1024, 2, 60): "e7ab0597b487b589",
}


def _stream(env_id: str, n: int, threads: int, steps: int) -> str:
    env = TrackingVectorEnv(n, num_threads=threads, **auv_gym.PRESETS[env_id])
    h = hashlib.sha256()
    obs, _ = env.reset(seed=12345)
    h.update(obs.tobytes())
    rng = np.random.default_rng(7)
    for _ in range(steps):
        a = rng.uniform(-1, 1, size=(n, 2)).astype(env.action_space.dtype)
        obs, rew, term, trunc, _ = env.step(a)
        for x in (obs, rew, term, trunc):
            h.update(np.ascontiguousarray(x).tobytes())
    env.close()
    return h.hexdigest()[:16]


@pytest.mark.skipif(
    (platform.system(), platform.machine()) != ("Linux", "x86_64"), reason="the hashes are those of Linux x86_64"
)
@pytest.mark.parametrize("case", sorted(GOLDEN), ids=lambda c: f"{c[0].split('/')[1]}-n{c[1]}-t{c[2]}")
def test_rollout_stream_bits_are_unchanged(case: tuple[str, int, int, int]) -> None:
    assert _stream(*case) == GOLDEN[case]
