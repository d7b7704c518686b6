"""Scores run folders (model.zip + vecnormalize.pkl) against NFTSM on suite v0 and decomposes
the score error into transient (t < 10 s) and settled (t >= 10 s) parts.

usage (from the repository root): python baselines/diagnosis/score.py OUT.json RUN_DIR [RUN_DIR ...]
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np

from auv_gym.benchmark import iqm, load_policy, run_benchmark


def spec_for(d: str):
    """load_policy for plain runs; for --obs-aug runs, the observation augmentation first."""
    from pathlib import Path
    rj = Path(d) / "run.json"
    if not (rj.exists() and "--obs-aug" in json.loads(rj.read_text()).get("argv", [])):
        return load_policy(f"{d}/model.zip")
    import pickle

    from stable_baselines3 import PPO
    from train_diag import augment

    from auv_gym.benchmark.policies import PolicySpec, _Predictor

    def build(config, seed):
        model = PPO.load(f"{d}/model.zip", device="cpu")
        with open(f"{d}/vecnormalize.pkl", "rb") as f:
            vn = pickle.load(f)
        vn.training = False
        pred = _Predictor(model, lambda o: np.asarray(vn.normalize_obs(augment(o)), dtype=np.float32))
        # the model's observation space is the augmented one (27); it reads the -v0 observation
        # (the first 17 columns the benchmark runner provides) and augments it itself
        pred.obs_dim = 17
        return pred

    return PolicySpec(Path(d).name, build, "sb3")


def parts(err, k10, big_k, lost):
    """Mean-square error per episode split into t < 10 s (first k10 steps) and t >= 10 s, both
    normalised by the episode length big_k; lost steps (NaN) count as an error of `lost` m."""
    err = np.where(np.isnan(err), lost, err)
    return (np.sum(err[:, :k10] ** 2, axis=1) / big_k, np.sum(err[:, k10:] ** 2, axis=1) / big_k)


def main() -> None:
    out = sys.argv[1]
    specs = [spec_for(d.rstrip("/")) for d in sys.argv[2:]]
    t0 = time.perf_counter()
    res = run_benchmark(specs, progress=False)
    rows = {}
    ref = "NFTSM"
    for p in res.policies:
        per = {}
        cf_tr, cf_st = [], []
        for s in res.summary[p]:
            run = res.runs[(p, s)]
            rr = res.runs[(ref, s)]
            e = run.errors[:, 1:]
            er = rr.errors[:, 1:]
            big_k = e.shape[1]
            k10 = round(10.0 / run.dt_s)
            lost = 5.0
            tr, st = parts(e, k10, big_k, lost)
            rtr, rst = parts(er, k10, big_k, lost)
            rrms = np.sqrt(rtr + rst).mean()
            # counterfactual scores: agent with NFTSM's transient / with NFTSM's settled part
            cf_tr.append(rrms / np.sqrt(rtr + st).mean())
            cf_st.append(rrms / np.sqrt(tr + rst).mean())
            per[s] = {
                "score": res.scores[p]["scenarios"][s]["score"],
                "rms_settled_median_ep": float(np.median([m.rms_error_settled_m for m in run.metrics])),
                "rms_settled_mean": res.summary[p][s]["rms_error_settled_m"]["mean"],
                "conv_time_mean": res.summary[p][s]["convergence_time_s"]["mean"]
                if "convergence_time_s" in res.summary[p][s] else None,
                "success": res.summary[p][s]["success"]["mean"],
                "transient_share_of_ms": float(tr.sum() / (tr.sum() + st.sum())),
                "score_if_nftsm_transient": float(cf_tr[-1]),
                "score_if_nftsm_settled": float(cf_st[-1]),
            }
        scores = [per[s]["score"] for s in per]
        rows[p] = {
            "suite_score": res.scores[p]["suite_score"],
            "ci": [res.scores[p]["ci_low"], res.scores[p]["ci_high"]],
            "median_settled_rms_m": float(np.median([per[s]["rms_settled_mean"] for s in per])),
            "success_rate": float(np.mean([x["success"] for s in res.episodes[p] for x in res.episodes[p][s]])),
            "iqm_if_nftsm_transient": float(iqm(cf_tr)),
            "iqm_if_nftsm_settled": float(iqm(cf_st)),
            "median_transient_share": float(np.median([per[s]["transient_share_of_ms"] for s in per])),
            "scenarios": per,
        }
        assert abs(iqm(scores) - rows[p]["suite_score"]) < 1e-9
    with open(out, "w") as f:
        json.dump(rows, f, indent=1)
    print(f"scored in {time.perf_counter() - t0:.0f} s")
    print(f"{'policy':28s} {'suite':>6s} {'settledRMS':>10s} {'succ':>5s} "
          f"{'ifNFTSMtrans':>12s} {'ifNFTSMsettl':>12s} {'trans%':>6s}")
    for p, r in rows.items():
        print(f"{p:28s} {r['suite_score']:6.3f} {r['median_settled_rms_m']:10.4f} {r['success_rate']:5.2f} "
              f"{r['iqm_if_nftsm_transient']:12.3f} {r['iqm_if_nftsm_settled']:12.3f} "
              f"{r['median_transient_share']:6.2f}")


if __name__ == "__main__":
    main()
