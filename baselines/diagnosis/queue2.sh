#!/bin/bash
# runs from the repository root (whatever the caller's directory) against the installed auv_gym;
# outputs go to $RUNS (default baselines/diagnosis/runs, relative to the repository root)
cd "$(dirname "$0")/../.."
D=baselines/diagnosis
R=${RUNS:-$D/runs}
mkdir -p "$R"
while [ ! -f $R/queue1.done ]; do sleep 5; done
run() { name=$1; shift; nice -n 10 python $D/train_diag.py --timesteps 500000 --seed 0 --out $R/$name "$@" > $R/$name.log 2>&1; }
run rmax3_s0 --config $D/cfg/rmax3.toml
run rmax3two_s0 --config $D/cfg/rmax3.toml --track two:1.0,0.1
run bodyhead_s0 --config $D/cfg/nohead.toml --body-heading 0.2
echo ALLDONE > $R/queue2.done
