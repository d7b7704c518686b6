#!/bin/bash
# runs from the repository root (whatever the caller's directory) against the installed auv_gym;
# outputs go to $RUNS (default baselines/diagnosis/runs, relative to the repository root)
cd "$(dirname "$0")/../.."
D=baselines/diagnosis
R=${RUNS:-$D/runs}
mkdir -p "$R"
run() { name=$1; shift; nice -n 10 python $D/train_diag.py --timesteps 500000 --seed 0 --out $R/$name "$@" > $R/$name.log 2>&1; }
run ts025_s0 --config $D/cfg/ts025.toml
run nopen_s0 --config $D/cfg/nopen.toml
run g995_s0 --config $D/cfg/g995.toml
run two_s0 --config $D/cfg/base.toml --track two:1.0,0.1
run nohead_s0 --config $D/cfg/nohead.toml
echo ALLDONE > $R/queue1.done
