#!/bin/bash
# runs from the repository root (whatever the caller's directory) against the installed auv_gym;
# outputs go to $RUNS (default baselines/diagnosis/runs, relative to the repository root)
cd "$(dirname "$0")/../.."
D=baselines/diagnosis
R=${RUNS:-$D/runs}
mkdir -p "$R"
while [ ! -f $R/queue2.done ]; do sleep 5; done
run() { name=$1; shift; nice -n 10 python $D/train_diag.py --timesteps 500000 --out $R/$name "$@" > $R/$name.log 2>&1; }
run base_s1 --seed 1 --config $D/cfg/base.toml
echo ALLDONE > $R/queue3.done
