"""Collects score_*.json (score.py's outputs) + run.json into one markdown table.

usage (from the repository root): python baselines/diagnosis/table.py [--runs DIR] > baselines/diagnosis/table.md
"""
import argparse
import glob
import json
import os
from pathlib import Path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=Path, default=Path(__file__).resolve().parent / "runs",
                   help="folder with the score_*.json files and the run folders (default: baselines/diagnosis/runs)")
    runs = p.parse_args().runs
    rows = {}
    for f in sorted(glob.glob(str(runs / "score_*.json"))):
        for p_name, r in json.load(open(f)).items():
            if p_name != "NFTSM":
                rows[p_name] = r
    print("| arm | steps | seed | wall s | suite score [95% CI] | median settled RMS [m] | success "
          "| score if NFTSM transient | score if NFTSM settled |")
    print("|---|---|---|---|---|---|---|---|---|")
    for p_name, r in rows.items():
        rj = runs / p_name / "run.json"
        j = json.load(open(rj)) if os.path.exists(rj) else {}
        steps = j.get("timesteps", "?")
        seed = j.get("seed", "?")
        wall = j.get("wall_time_s", "?")
        print(f"| {p_name} | {steps} | {seed} | {wall} | {r['suite_score']:.3f} [{r['ci'][0]:.2f}, {r['ci'][1]:.2f}] "
              f"| {r['median_settled_rms_m']:.4f} | {r['success_rate']:.2f} | {r['iqm_if_nftsm_transient']:.3f} "
              f"| {r['iqm_if_nftsm_settled']:.3f} |")


if __name__ == "__main__":
    main()
