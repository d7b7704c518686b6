"""Rendering: rgb_array frames, RecordVideo, and the human mode on a non-interactive backend."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import auv_gym


def _frames(env_id: str, n: int = 40) -> list[np.ndarray]:
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frames = [env.render()]
    for _ in range(n):
        env.step(np.array([1.0, 0.3], dtype=np.float32))
        frames.append(env.render())
    env.close()
    return frames


@pytest.mark.parametrize("env_id", auv_gym.ENV_IDS)
def test_rgb_array_frames(env_id: str) -> None:
    frames = _frames(env_id)
    for f in frames:
        assert f.shape == (480, 480, 3) and f.dtype == np.uint8
    # the picture changes as the vehicle moves, and is not blank
    assert not np.array_equal(frames[0], frames[-1])
    assert len(np.unique(frames[-1].reshape(-1, 3), axis=0)) > 5


def _yellow_centroid(frame: np.ndarray) -> np.ndarray:
    mask = (frame[..., 0] > 200) & (frame[..., 1] > 170) & (frame[..., 2] < 120)
    ys, xs = np.nonzero(mask)
    assert xs.size > 0, "hull not drawn"
    return np.array([xs.mean(), ys.mean()])


def test_the_drawn_hull_follows_the_vehicle() -> None:
    # a wide lost-track distance: the 60 steps stay within one episode (stepping on after the
    # lost track raises ResetNeeded)
    env = auv_gym.TrackingEnv(render_mode="rgb_array", trajectory="paper_line", init="paper", lost_track_m=20.0)
    env.reset(seed=0)
    c0 = _yellow_centroid(env.render())
    for _ in range(60):
        env.step(np.array([1.0, 0.0], dtype=np.float32))
    c1 = _yellow_centroid(env.render())
    # heading 0: the vehicle moved towards +x, i.e. to the right in the image
    assert c1[0] - c0[0] > 5 and abs(c1[1] - c0[1]) < 0.5 * (c1[0] - c0[0])


def test_render_without_mode_warns_and_returns_none() -> None:
    env = auv_gym.TrackingEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render"):
        assert env.render() is None


def test_record_video(tmp_path) -> None:
    env = gym.make("auv_gym/PaperCircle-v0", render_mode="rgb_array", horizon_s=3.0)
    folder = tmp_path / "videos"  # must not exist yet, or RecordVideo warns about overwriting
    env = gym.wrappers.RecordVideo(env, str(folder), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    videos = list(folder.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_human_mode_draws_without_error() -> None:
    import matplotlib

    matplotlib.use("Agg")
    env = auv_gym.TrackingEnv(render_mode="human")
    env.reset(seed=0)
    env.step(np.zeros(2, dtype=np.float32))
    env.close()


def test_frames_are_writable_arrays() -> None:
    """A caller may annotate a frame in place (overlays, text): every frame is writable and
    its own (drawing on it changes neither the env nor the next frame)."""
    from auv_gym.envs.vector import TrackingVectorEnv

    env = auv_gym.TrackingEnv(render_mode="rgb_array")
    env.reset(seed=0)
    f = env.render()
    assert f is not None and f.flags.writeable
    before = f.copy()
    f[:10, :10] = 0
    assert np.array_equal(env.render(), before)
    venv = TrackingVectorEnv(2, render_mode="rgb_array")
    venv.reset(seed=0)
    frames = venv.render()
    assert frames is not None and all(x.flags.writeable for x in frames)
    pytest.importorskip("stable_baselines3")
    from auv_gym.wrappers.sb3 import TrackingSB3VecEnv

    sb3 = TrackingSB3VecEnv(2, render_mode="rgb_array")
    sb3.reset()
    assert all(x is not None and x.flags.writeable for x in sb3.get_images())
    tiled = sb3.render()
    assert tiled is not None and tiled.flags.writeable
