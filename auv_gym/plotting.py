"""Matplotlib figures shared by the CLI commands (optional dependency ``auv-gym[plot]``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray


def _plt() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover
        raise ImportError("plots need matplotlib: pip install 'auv-gym[plot]'") from e
    return plt


def plot_rollout(states: NDArray[np.float64], refs: NDArray[np.float64], dt_s: float, path: Path,
                 title: str = "") -> None:
    """Trajectory in the plane and position error over time, for one rollout."""
    plt = _plt()
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.5))
    ax0.plot(refs[:, 0], refs[:, 1], "--", color="0.4", label="reference")
    ax0.plot(states[:, 0], states[:, 1], color="C0", label="vehicle")
    ax0.plot(states[0, 0], states[0, 1], "o", color="C0")
    ax0.set_xlabel("x [m]")
    ax0.set_ylabel("y [m]")
    ax0.set_aspect("equal", adjustable="datalim")
    ax0.legend()
    t = np.arange(len(states)) * dt_s
    err = np.hypot(states[:, 0] - refs[:, 0], states[:, 1] - refs[:, 1])
    ax1.plot(t, err)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("|p - p_d| [m]")
    ax1.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
