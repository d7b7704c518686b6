"""Rendering of the tracking task: ``rgb_array`` frames drawn with Pillow, ``human`` shown
with Matplotlib. Both are optional dependencies (``pip install auv-gym[plot]``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Renderer"]

SIZE = 480
#: REMUS-class hull length [m]; drawn larger when the view is wide so the vehicle stays visible.
HULL_LENGTH_M = 1.6


def _require_pillow() -> Any:
    try:
        from PIL import Image, ImageDraw
    except ImportError as e:  # pragma: no cover - exercised only without Pillow
        raise ImportError(
            "rendering needs Pillow: pip install 'auv-gym[plot]' (or pip install pillow)"
        ) from e
    return Image, ImageDraw


class Renderer:
    """Draws the reference path, the trail, the vehicle (hull and heading) and the errors."""

    def __init__(self, env: Any) -> None:
        self._image, self._draw = _require_pillow()
        self._fig: Any = None
        self._ax: Any = None
        self._im: Any = None
        self.reset(env)

    def reset(self, env: Any) -> None:
        horizon = env.max_episode_steps * env.dt_s
        ts = np.linspace(0.0, horizon, 400)
        ref = np.array([env.reference(float(t))[:2] for t in ts])
        self._path = ref
        self._trail: list[tuple[float, float]] = []
        s = env.state
        self._trail.append((float(s[0]), float(s[1])))
        self._lo, self._hi = ref.min(axis=0), ref.max(axis=0)
        self._fit(float(s[0]), float(s[1]))

    def _fit(self, x: float, y: float) -> None:
        """Grows the view so that it holds the reference path and the whole trail."""
        self._lo = np.minimum(self._lo, [x, y])
        self._hi = np.maximum(self._hi, [x, y])
        self._centre = (self._lo + self._hi) / 2
        self._half = max(float((self._hi - self._lo).max()) / 2 * 1.15, 2.0)

    def record(self, env: Any) -> None:
        s = env.state
        self._trail.append((float(s[0]), float(s[1])))
        self._fit(float(s[0]), float(s[1]))

    def _px(self, x: float, y: float) -> tuple[float, float]:
        scale = SIZE / (2 * self._half)
        return ((x - self._centre[0]) * scale + SIZE / 2, SIZE / 2 - (y - self._centre[1]) * scale)

    def frame(self, env: Any) -> NDArray[np.uint8]:
        img = self._image.new("RGB", (SIZE, SIZE), (14, 40, 66))
        d = self._draw.Draw(img)
        # grid every 1, 5 or 10 m depending on the view
        step = 1.0 if self._half < 6 else 5.0 if self._half < 30 else 10.0
        g0 = math.floor((self._centre[0] - self._half) / step) * step
        g1 = math.floor((self._centre[1] - self._half) / step) * step
        for k in range(int(2 * self._half / step) + 2):
            x = g0 + k * step
            d.line([self._px(x, self._centre[1] - 2 * self._half), self._px(x, self._centre[1] + 2 * self._half)],
                   fill=(24, 56, 86))
            y = g1 + k * step
            d.line([self._px(self._centre[0] - 2 * self._half, y), self._px(self._centre[0] + 2 * self._half, y)],
                   fill=(24, 56, 86))
        d.line([self._px(float(x), float(y)) for x, y in self._path], fill=(150, 150, 150), width=2)
        if len(self._trail) > 1:
            d.line([self._px(x, y) for x, y in self._trail], fill=(80, 170, 255), width=2)
        ref = env.reference()
        rx, ry = self._px(float(ref[0]), float(ref[1]))
        d.ellipse([rx - 5, ry - 5, rx + 5, ry + 5], fill=(255, 80, 80))
        s = env.state
        x, y, psi = float(s[0]), float(s[1]), float(s[2])
        length = max(HULL_LENGTH_M, 0.06 * 2 * self._half)
        width = length * 0.22
        c, sn = math.cos(psi), math.sin(psi)
        hull = []
        for bx, by in [(0.5, 0.0), (0.3, 0.5), (-0.5, 0.5), (-0.5, -0.5), (0.3, -0.5)]:
            px, py = bx * length, by * width
            hull.append(self._px(x + c * px - sn * py, y + sn * px + c * py))
        d.polygon(hull, fill=(255, 210, 60), outline=(40, 30, 0))
        d.line([self._px(x, y), self._px(x + c * length, y + sn * length)], fill=(255, 255, 255), width=2)
        d.line([self._px(x, y), (rx, ry)], fill=(255, 80, 80), width=1)
        t = env.elapsed_steps * env.dt_s
        err = math.hypot(x - float(ref[0]), y - float(ref[1]))
        d.text((8, 8), f"t = {t:6.2f} s   |e| = {err:6.3f} m", fill=(255, 255, 255))
        d.text((8, 22), f"u = {s[3]:+.2f} m/s  v = {s[4]:+.2f} m/s  r = {s[5]:+.2f} rad/s", fill=(255, 255, 255))
        # a writable copy (np.asarray of a Pillow image is read-only): callers annotate frames
        return np.array(img, dtype=np.uint8)

    def show(self, frame: NDArray[np.uint8]) -> None:
        try:
            import matplotlib.pyplot as plt
        except ImportError as e:  # pragma: no cover
            raise ImportError("render_mode='human' needs matplotlib: pip install 'auv-gym[plot]'") from e
        if self._fig is None:
            plt.ion()
            self._fig, self._ax = plt.subplots(figsize=(5, 5))
            self._ax.set_axis_off()
            self._im = self._ax.imshow(frame)
        else:
            self._im.set_data(frame)
        self._fig.canvas.draw_idle()
        plt.pause(0.001)

    def close(self) -> None:
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = None
