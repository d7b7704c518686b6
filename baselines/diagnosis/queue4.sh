#!/bin/bash
# runs from the repository root (whatever the caller's directory) against the installed auv_gym;
# outputs go to $RUNS (default baselines/diagnosis/runs, relative to the repository root)
cd "$(dirname "$0")/../.."
D=baselines/diagnosis
R=${RUNS:-$D/runs}
mkdir -p "$R"
while [ ! -f $R/queue3.done ]; do sleep 5; done
run() { name=$1; shift; nice -n 10 python $D/train_diag.py --timesteps 500000 --out $R/$name "$@" > $R/$name.log 2>&1; }
run obsbh_s0 --seed 0 --config $D/cfg/nohead.toml --body-heading 0.2 --obs-aug
run obs_s0 --seed 0 --config $D/cfg/base.toml --obs-aug
echo ALLDONE > $R/queue4.done
