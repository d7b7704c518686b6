"""Mean actions / error in the first seconds (random_calm), NFTSM vs agents.

usage (from the repository root): python baselines/diagnosis/transient.py RUN_DIR...
"""
import sys

import numpy as np
from rollout import rollout

from auv_gym.benchmark import get_suite, load_policy

scn = get_suite("v0", ["random_calm"])[0]
for nm in ["nftsm", *[f"{d}/model.zip" for d in sys.argv[1:]]]:
    err, act, obs, _rew, dt = rollout(scn, load_policy(nm))
    print(nm)
    for t in [0.25, 0.5, 1, 1.5, 2, 3, 4, 6, 8]:
        k = int(t / dt) - 1
        print(f"  t={t:4.2f} |e|={err[k].mean():.3f} a_u={act[k, :, 0].mean():+.2f} "
              f"|a_r|={np.abs(act[k, :, 1]).mean():.2f} u={obs[k, :, 4].mean():.2f} "
              f"e_surge={obs[k, :, 13].mean():+.3f} |e_sway|={np.abs(obs[k, :, 14]).mean():.3f}")
