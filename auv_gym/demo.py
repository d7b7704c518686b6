"""``auv-gym demo``: a short rollout of a simple line-of-sight law, plotted to PNG (the text of
``auv-gym demo --help`` is :data:`DESCRIPTION` and :data:`EPILOG`)."""

from __future__ import annotations

import argparse

import numpy as np
from numpy.typing import NDArray


def run(args: argparse.Namespace) -> int:
    """A short rollout of the built-in demo policy on a registered id, plotted to PNG."""
    import gymnasium as gym

    import auv_gym
    from auv_gym.cli import UsageError, check_out_dir
    from auv_gym.plotting import plot_rollout

    if args.env not in auv_gym.ENV_IDS:
        raise UsageError(f"--env {args.env!r}: the demo runs the auv_gym ids: {', '.join(auv_gym.ENV_IDS)}")
    out = check_out_dir(args.out)
    env = gym.make(args.env)
    raw = env.unwrapped
    if not isinstance(raw, auv_gym.TrackingEnv):  # a re-registered id
        raise UsageError(f"--env {args.env!r} is not an auv_gym.TrackingEnv (it makes {type(raw).__name__})")
    obs, info = env.reset(seed=args.seed)
    xs, refs = [raw.state.copy()], [raw.reference()]
    total, steps = 0.0, 0
    done = False
    while not done:
        action = _demo_action(obs)
        obs, rew, term, trunc, info = env.step(action)
        xs.append(raw.state.copy())
        refs.append(raw.reference())
        total += float(rew)
        steps += 1
        done = term or trunc
    out.mkdir(parents=True, exist_ok=True)
    png = out / "demo_trajectory.png"
    plot_rollout(np.array(xs), np.array(refs), raw.dt_s, png, title=f"{args.env}, seed {args.seed}")
    print(f"{args.env}: {steps} steps, return {total:.2f}, final error {info['pos_error']:.3f} m -> {png}")
    return 0


def _demo_action(obs: NDArray[np.float32]) -> NDArray[np.float32]:
    """A crude proportional line-of-sight law, used only by the demo."""
    x_e, y_e, c, s = (float(v) for v in obs[:4])
    u = float(obs[4])
    vx, vy = float(obs[7]), float(obs[8])
    # aim at the reference point plus its velocity
    ax, ay = -x_e + 2.0 * vx, -y_e + 2.0 * vy
    heading_err = np.arctan2(c * ay - s * ax, c * ax + s * ay)
    speed_cmd = min(1.5, np.hypot(ax, ay) / 2.0)
    a_u = np.clip(0.2 * (speed_cmd - u) + 0.1 * speed_cmd, -1, 1)
    a_r = np.clip(0.8 * heading_err - 0.5 * float(obs[6]), -1, 1)
    return np.array([a_u, a_r], dtype=np.float32)


DESCRIPTION = """\
A short rollout of a simple proportional line-of-sight law (not one of the
benchmark's baselines) on a registered id, plotted to PNG.

Prints the number of steps, the return and the final position error, and
writes demo_trajectory.png (the path and the reference) to --out."""

EPILOG = """\
examples:
  auv-gym demo
  auv-gym demo --env auv_gym/PaperCircle-v0 --seed 3 --out out/demo_circle"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from auv_gym.cli import int_in

    p.add_argument("--env", default="auv_gym/Tracking-v0", metavar="ID",
                   help="an auv_gym id (default: auv_gym/Tracking-v0)")
    p.add_argument("--seed", type=int_in(0, 2**64 - 1), default=0, help="reset seed (default: 0)")
    p.add_argument("--out", default="out/demo", metavar="DIR", help="output folder (default: out/demo)")
