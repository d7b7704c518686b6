"""Largest |r| and |v|, |u| per scenario for NFTSM (and agents).

usage (from the repository root): python baselines/diagnosis/maxr.py RUN_DIR...
"""
import sys

import numpy as np
from rollout import rollout

from auv_gym.benchmark import get_suite, load_policy

for nm in ["nftsm", *[f"{d}/model.zip" for d in sys.argv[1:]]]:
    out = []
    for scn in get_suite("v0"):
        _err, _act, obs, _rew, _dt = rollout(scn, load_policy(nm))
        out.append(f"{scn.name}:{np.abs(obs[:, :, 6]).max():.2f}/{np.percentile(np.abs(obs[:, :, 6]), 99):.2f}")
    print(nm, "max|r|/p99|r| [rad/s]:", " ".join(out))
