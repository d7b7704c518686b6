"""Per-episode settled behaviour: surge sign, yaw rate, yaw action (t >= 10 s).

usage (from the repository root): python baselines/diagnosis/modes.py SCENARIO RUN_DIR...
"""
import sys

import numpy as np
from rollout import rollout
from score import spec_for

from auv_gym.benchmark import get_suite, load_policy

scn = get_suite("v0", [sys.argv[1]])[0]
for nm in ["nftsm", *sys.argv[2:]]:
    err, act, obs, _rew, dt = rollout(scn, load_policy(nm) if nm == "nftsm" else spec_for(nm.rstrip("/")))
    st = slice(int(10 / dt), None)
    u = obs[st, :, 4]
    r = obs[st, :, 6]
    ar = act[st, :, 1]
    e = err[st]
    back = (u.mean(0) < 0)
    med_fwd = np.median(e[:, ~back]) if (~back).any() else float('nan')
    med_rev = np.median(e[:, back]) if back.any() else float('nan')
    flips = np.mean(np.abs(np.diff(np.sign(ar), axis=0)) > 0) / dt
    print(f"{nm}: episodes reversing (mean u<0): {back.sum()}/{len(back)}; settled |e| median fwd {med_fwd:.4f} "
          f"rev {med_rev:.4f}; mean|r| {np.abs(r).mean():.3f} rad/s; std r {r.std(0).mean():.3f}; "
          f"mean|a_r| {np.abs(ar).mean():.2f}; mean a_r {ar.mean():+.2f}; sign changes of a_r per s {flips:.2f}")
