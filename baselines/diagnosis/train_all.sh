#!/bin/bash
# The diagnosis's training runs (500 k steps each), one after the other: all of them, or the
# ones named on the command line (e.g. `bash train_all.sh obs_s0 obs_s1`). Runs from the
# repository root whatever the caller's directory, against the installed auv_gym; each run
# writes $RUNS/NAME/ and logs to $RUNS/NAME.log ($RUNS defaults to baselines/diagnosis/runs).
set -euo pipefail
cd "$(dirname "$0")/../.."
D=baselines/diagnosis
R=${RUNS:-$D/runs}
mkdir -p "$R"
# name | train_diag.py arguments (besides --timesteps and --out)
RUNS_TABLE="
base_s0     --seed 0 --config $D/cfg/base.toml
ts01_s0     --seed 0 --config $D/cfg/ts01.toml
ts025_s0    --seed 0 --config $D/cfg/ts025.toml
nopen_s0    --seed 0 --config $D/cfg/nopen.toml
g995_s0     --seed 0 --config $D/cfg/g995.toml
two_s0      --seed 0 --config $D/cfg/base.toml --track two:1.0,0.1
nohead_s0   --seed 0 --config $D/cfg/nohead.toml
rmax3_s0    --seed 0 --config $D/cfg/rmax3.toml
rmax3two_s0 --seed 0 --config $D/cfg/rmax3.toml --track two:1.0,0.1
bodyhead_s0 --seed 0 --config $D/cfg/nohead.toml --body-heading 0.2
base_s1     --seed 1 --config $D/cfg/base.toml
obsbh_s0    --seed 0 --config $D/cfg/nohead.toml --body-heading 0.2 --obs-aug
obs_s0      --seed 0 --config $D/cfg/base.toml --obs-aug
obsbh_s1    --seed 1 --config $D/cfg/nohead.toml --body-heading 0.2 --obs-aug
obsbhtwo_s0 --seed 0 --config $D/cfg/nohead.toml --body-heading 0.2 --obs-aug --track two:1.0,0.1
obs_s1      --seed 1 --config $D/cfg/base.toml --obs-aug
"
known=" $(awk 'NF {printf "%s ", $1}' <<< "$RUNS_TABLE")"
for want in "$@"; do
    [[ "$known" == *" $want "* ]] || { echo "unknown run '$want'; known:$known" >&2; exit 2; }
done
while read -r name args; do
    [ -n "$name" ] || continue
    if [ $# -gt 0 ] && [[ " $* " != *" $name "* ]]; then continue; fi
    echo "== $name"
    # shellcheck disable=SC2086  # the table's arguments are split on purpose
    nice -n 10 python $D/train_diag.py --timesteps 500000 --out "$R/$name" $args > "$R/$name.log" 2>&1
done <<< "$RUNS_TABLE"
