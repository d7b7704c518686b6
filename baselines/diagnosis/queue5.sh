#!/bin/bash
# runs from the repository root (whatever the caller's directory) against the installed auv_gym;
# outputs go to $RUNS (default baselines/diagnosis/runs, relative to the repository root)
cd "$(dirname "$0")/../.."
D=baselines/diagnosis
R=${RUNS:-$D/runs}
mkdir -p "$R"
run() { name=$1; shift; nice -n 10 python $D/train_diag.py --timesteps 500000 --out $R/$name "$@" > $R/$name.log 2>&1; }
run obsbh_s1 --seed 1 --config $D/cfg/nohead.toml --body-heading 0.2 --obs-aug
run obsbhtwo_s0 --seed 0 --config $D/cfg/nohead.toml --body-heading 0.2 --obs-aug --track two:1.0,0.1
echo ALLDONE > $R/queue5.done
