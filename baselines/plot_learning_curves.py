"""Learning curves of the reference agents, from each shipped agent's evaluations.csv (written by
`auv-gym train`; read through the registry `auv_gym.agents`):

- `results/learning_curves.png`: the -v0/-v1 agents (config version 1), held-out score (4
  scenarios of the evaluation suite) against environment steps;
- `results/learning_curves_v3.png`: the -v3 agents (config version 2), validation score (every
  scenario on validation seeds) against environment steps and against training wall time, with
  the runs of `results/training/` (not shipped: the fast config's run).

Usage:

    python baselines/plot_learning_curves.py
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from auv_gym import agents

ROOT = Path(__file__).resolve().parent


def main(out: Path = ROOT / "results" / "learning_curves.png") -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4))
    for k, name in enumerate(n for n in agents.names() if "_v3_" not in n):
        rows = agents.evaluations(name)
        steps = [int(r["timesteps"]) for r in rows]
        # PPO v0 blue, PPO v1 green, PPO under domain randomisation orange, SAC v0 red, SAC v1 purple
        color = {("ppo", False): "C0", ("ppo", True): "C2", ("sac", False): "C3", ("sac", True): "C4"}[
            (name[:3], "_v1_" in name)] if "_dr_" not in name else "C1"
        style = ["-", "--", ":"][int(name[-1]) % 3 if name[-1].isdigit() else k % 3]
        ax0.plot(steps, [float(r["heldout_score"]) for r in rows], style, color=color, label=name)
        ax1.semilogy(steps, [float(r["heldout_rms_error_m"]) for r in rows], style, color=color,
                     label=name)
    ax0.axhline(1.0, color="0.3", lw=0.8, ls="--", label="tuned NFTSM")
    ax0.set_xlabel("environment steps")
    ax0.set_ylabel("held-out score (IQM of 4 scenarios)")
    ax1.set_xlabel("environment steps")
    ax1.set_ylabel("held-out mean RMS error [m]")
    for ax in (ax0, ax1):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Reference agents (PPO/SAC on RandomTracking-v0 and -v1, PPO on RandomTrackingDR-v0), "
                 "held-out score during training")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")
    plot_v3(plt, out.with_name("learning_curves_v3.png"))
    return 0


def _csv(path: Path) -> list[dict[str, str]]:
    lines = path.read_text().split()
    head = lines[0].split(",")
    return [dict(zip(head, line.split(","), strict=True)) for line in lines[1:]]


def plot_v3(plt: Any, out: Path) -> None:
    runs = {name: _csv(agents.path(name) / "evaluations.csv") for name in agents.names() if "_v3_" in name}
    for d in sorted((ROOT / "results" / "training").glob("*/evaluations.csv")):
        runs[f"{d.parent.name} (not shipped)"] = _csv(d)
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4))
    # one colour per run (matplotlib's default cycle has 10, fewer than the runs)
    colours = plt.get_cmap("tab20").colors
    for k, (name, rows) in enumerate(runs.items()):
        score = [float(r["heldout_score"]) for r in rows]
        c = colours[k % len(colours)]
        ax0.plot([int(r["timesteps"]) for r in rows], score, "-o", ms=3, color=c, label=name)
        ax1.plot([float(r["wall_time_s"]) / 60 for r in rows], score, "-o", ms=3, color=c, label=name)
    for ax, xlabel in ((ax0, "environment steps"), (ax1, "training wall time [min] (shared 2-core machine)")):
        for level in (0.85, 0.95):
            ax.axhline(level, color="0.6", lw=0.6, ls=":")
        ax.axhline(1.0, color="0.3", lw=0.8, ls="--", label="tuned NFTSM")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("validation score (IQM of 13 scenarios)")
        ax.grid(True, alpha=0.3)
    # one legend beside both panels: inside them it hid the curves
    handles, labels = ax0.get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle("Task version 3 agents (config version 2): validation score during training")
    fig.tight_layout()
    fig.savefig(out, dpi=100, bbox_inches="tight")
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
