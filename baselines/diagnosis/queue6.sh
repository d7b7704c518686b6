#!/bin/bash
# runs from the repository root (whatever the caller's directory) against the installed auv_gym;
# outputs go to $RUNS (default baselines/diagnosis/runs, relative to the repository root)
cd "$(dirname "$0")/../.."
D=baselines/diagnosis
R=${RUNS:-$D/runs}
mkdir -p "$R"
while [ ! -f $R/queue5.done ]; do sleep 5; done
nice -n 10 python $D/train_diag.py --timesteps 500000 --out $R/obs_s1 --seed 1 --config $D/cfg/base.toml --obs-aug > $R/obs_s1.log 2>&1
echo ALLDONE > $R/queue6.done
