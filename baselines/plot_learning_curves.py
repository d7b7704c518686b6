"""Learning curves of the reference agents: held-out benchmark score against environment steps,
from each shipped agent's evaluations.csv (written by `auv-gym train`; read through the registry
`auv_gym.agents`). Usage:

    python baselines/plot_learning_curves.py            # -> baselines/results/learning_curves.png
"""

from __future__ import annotations

import sys
from pathlib import Path

from auv_gym import agents

ROOT = Path(__file__).resolve().parent


def main(out: Path = ROOT / "results" / "learning_curves.png") -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4))
    for k, name in enumerate(agents.names()):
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
