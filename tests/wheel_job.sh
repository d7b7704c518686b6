#!/usr/bin/env bash
# The wheel job (issue 12): auv-gym works from its wheel alone, outside the checkout, without Rust.
#
#  1. builds the sdist (`maturin sdist`), then the release wheel FROM that sdist in a temporary
#     folder (so the sdist is shown to build, and the wheel is what a user of the sdist gets),
#     and checks the wheel: abi3, its manylinux tag, at most 20 MB, the package data inside
#     (shipped agents, training configs, tuned gains), nothing from a training run (checkpoints/,
#     tb/) and no __pycache__;
#  2. makes a virtual environment in that temporary folder and installs the wheel with the
#     extras it needs (sb3, plot);
#  3. with no cargo or rustc on PATH and the temporary folder as working directory, runs
#     `auv-gym bench --episodes 2` (the scoreboard must list every shipped agent), a 2048-step
#     `auv-gym train --algo ppo` with no --config, `auv-gym reproduce` (its tables must equal the
#     committed docs/reproduce/tables.{json,md} byte for byte) and a 3-point
#     `auv-gym robustness` sweep.
#
# The environment: torch with its CUDA libraries is several GB, and re-installing it into every
# fresh environment would dominate the job (there is no pip cache on a fresh CI machine), so the
# environment borrows the heavy third-party packages already installed in the interpreter that
# runs this script: a .pth in the venv appends that interpreter's site-packages as a plain
# directory, at the end of sys.path. Unlike --system-site-packages this runs none of that
# directory's .pth files, so the editable install of the checkout (tests/run_all.sh's
# `pip install -e .`) is not on sys.path. The job asserts that auv_gym and its entry point come
# from the venv and that no checkout is on sys.path.
#
# Usage: bash tests/wheel_job.sh   (needs cargo to build; maturin and ziglang are pip-installed)
#        AUV_GYM_WHEEL=path/to.whl bash tests/wheel_job.sh   (skips the wheel build, for iterating)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
PY="${PYTHON:-python3}"
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_ROOT_USER_ACTION=ignore
START=$SECONDS
WORK="$(mktemp -d "${TMPDIR:-/tmp}/auv-gym-wheel-job.XXXXXX")"
trap 'rm -rf "$WORK"' EXIT
case "$WORK/" in "$ROOT"/*) echo "wheel job: $WORK is inside the checkout" >&2; exit 1 ;; esac
step() { echo "== wheel job [$((SECONDS - START)) s]: $*"; }

"$PY" -m pip install --quiet "maturin>=1.7,<2" "ziglang<0.18"
if [ -n "${AUV_GYM_WHEEL:-}" ]; then
  # for iterating on the checks below: take a wheel built before (CI never sets this)
  step "prebuilt wheel $AUV_GYM_WHEEL and a fresh sdist"
  mkdir -p "$WORK/dist" && cp "$AUV_GYM_WHEEL" "$WORK/dist/"
  (cd "$ROOT" && "$PY" -m maturin sdist --out "$WORK/sdist" > "$WORK/sdist.log" 2>&1) || { cat "$WORK/sdist.log" >&2; exit 1; }
  SDIST="$(ls "$WORK"/sdist/auv_gym-*.tar.gz)"
  WHEEL="$(ls "$WORK"/dist/auv_gym-*.whl)"
else
  step "sdist and wheel (release, from the sdist)"
  (cd "$ROOT" && "$PY" -m maturin sdist --out "$WORK/sdist" > "$WORK/sdist.log" 2>&1) || { cat "$WORK/sdist.log" >&2; exit 1; }
  SDIST="$(ls "$WORK"/sdist/auv_gym-*.tar.gz)"
  # unpacked outside the checkout, at a fixed place with a Rust build cache beside it, so that a
  # rerun compiles only auv_core and auv_py, not their dependencies. The sdist's files all carry
  # one fixed mtime, and cargo tells a changed path crate by mtime: unpacked with -m (mtime =
  # now), they are always rebuilt, never taken stale from the cache.
  CACHE="${TMPDIR:-/tmp}/auv-gym-wheel-job-cache"
  SRC_PARENT="$CACHE/src"
  rm -rf "$SRC_PARENT" && mkdir -p "$SRC_PARENT"
  tar -xzmf "$SDIST" -C "$SRC_PARENT"
  SRC="$(ls -d "$SRC_PARENT"/auv_gym-*)"
  if ! (cd "$SRC" && CARGO_TARGET_DIR="$CACHE/target" "$PY" -m maturin build --release --zig \
        --compatibility manylinux2014 --out "$WORK/dist" > "$WORK/build.log" 2>&1); then
    tail -n 40 "$WORK/build.log" >&2; echo "wheel job: the wheel did not build from the sdist" >&2; exit 1
  fi
  grep -E "Built wheel" "$WORK/build.log"
  WHEEL="$(ls "$WORK"/dist/auv_gym-*.whl)"
fi
# the one version: the Cargo workspace's
CARGO_VERSION="$("$PY" -c 'import sys, tomllib; print(tomllib.load(open(sys.argv[1], "rb"))["workspace"]["package"]["version"])' "$ROOT/Cargo.toml")"
"$PY" - "$WHEEL" "$SDIST" "$ROOT" "$CARGO_VERSION" <<'EOF'
import pathlib, sys, tarfile, zipfile
wheel, sdist, root = (pathlib.Path(a) for a in sys.argv[1:4])
name = wheel.name
size = wheel.stat().st_size
print(f"{name}: {size / 1e6:.2f} MB; sdist {sdist.name}: {sdist.stat().st_size / 1e6:.2f} MB")
# 25 shipped agents (0.55 MB per PPO agent, 0.95 MB per SAC agent) are most of it
assert size <= 20_000_000, f"the wheel is {size / 1e6:.1f} MB, over the 20 MB budget"
assert "-cp311-abi3-" in name, f"not an abi3 wheel: {name}"
assert "manylinux2014_x86_64" in name or "manylinux_2_17_x86_64" in name, f"not manylinux2014: {name}"
names = zipfile.ZipFile(wheel).namelist()
agents = sorted({n.split("/")[2] for n in names if n.startswith("auv_gym/agents/") and n.count("/") == 3})
in_checkout = sorted(p.name for p in (root / "auv_gym" / "agents").iterdir() if p.is_dir() and p.name[0] not in "_.")
assert agents == in_checkout, f"the wheel's agents {agents} are not the checkout's {in_checkout}"
for a in agents:
    for f in ("model.zip", "vecnormalize.pkl", "run.json", "evaluations.csv"):
        assert f"auv_gym/agents/{a}/{f}" in names, f"{a}/{f} missing from the wheel"
for f in ("auv_gym/agents/__init__.py", "auv_gym/configs/ppo.toml", "auv_gym/configs/sac.toml",
          "auv_gym/configs/ppo_v1.toml", "auv_gym/configs/sac_v1.toml", "auv_gym/configs/ppo_fast.toml",
          "auv_gym/configs/ppo_wide.toml",
          "auv_gym/data/tuned_gains.json", "auv_gym/data/tuned_gains_v1.json", "auv_gym/py.typed", "auv_gym/_core.pyi", "auv_gym/_core.abi3.so"):
    assert f in names, f"{f} missing from the wheel"
bad = [n for n in names if "/checkpoints/" in n or "/tb/" in n or "__pycache__" in n or n.endswith(".pyc")]
assert not bad, f"the wheel carries build or training leftovers: {bad[:5]}"
meta = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
wheel_version = next(line.split(": ", 1)[1] for line in meta.splitlines() if line.startswith("Version: "))
print(f"{len(agents)} shipped agents in the wheel: {', '.join(agents)}; metadata version {wheel_version}")
assert wheel_version == sys.argv[4], f"the wheel's version {wheel_version} is not the Cargo workspace's {sys.argv[4]}"
assert f"-{sys.argv[4]}-" in name and sdist.name == f"auv_gym-{sys.argv[4]}.tar.gz", (name, sdist.name)
with tarfile.open(sdist) as tf:
    members = tf.getnames()
assert any(m.endswith("/rust/core/Cargo.toml") for m in members), "the sdist lacks rust/core"
EOF

step "virtual environment in $WORK/venv"
"$PY" -m venv "$WORK/venv"
VPY="$WORK/venv/bin/python"
BASE_SITE="$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
BASE_PLAT="$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["platlib"])')"
VSITE="$("$VPY" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
printf '%s\n' "$BASE_SITE" "$BASE_PLAT" | sort -u > "$VSITE/zz_borrowed_base_packages.pth"
# the wheel itself (forced: the base interpreter may hold an editable auv-gym of the same
# version, which pip would otherwise take as already installed), then its extras' requirements
"$VPY" -m pip install --quiet --no-deps --force-reinstall "$WHEEL"
"$VPY" -m pip install --quiet "$WHEEL[sb3,plot]"
echo "installed in the venv itself: $(ls "$VSITE" | grep -E '\.dist-info$' | sed 's/\.dist-info$//' | tr '\n' ' ')"

step "no cargo on PATH, working directory $WORK"
NEWPATH=""
IFS=: read -ra DIRS <<< "$PATH"
for d in "${DIRS[@]}"; do
  [ -n "$d" ] && [ ! -x "$d/cargo" ] && [ ! -x "$d/rustc" ] && NEWPATH="${NEWPATH:+$NEWPATH:}$d"
done
export PATH="$WORK/venv/bin:$NEWPATH"
unset PYTHONPATH CARGO_TARGET_DIR VIRTUAL_ENV
if command -v cargo >/dev/null || command -v rustc >/dev/null; then echo "cargo/rustc still on PATH" >&2; exit 1; fi
cd "$WORK"
[ "$(command -v auv-gym)" = "$WORK/venv/bin/auv-gym" ] || { echo "auv-gym is not the venv's: $(command -v auv-gym)" >&2; exit 1; }
python - "$ROOT" "$WORK" "$CARGO_VERSION" <<'EOF'
import os, sys
root, work, version = os.path.realpath(sys.argv[1]), os.path.realpath(sys.argv[2]), sys.argv[3]
import auv_gym
from auv_gym import agents
pkg = os.path.realpath(os.path.dirname(auv_gym.__file__))
assert pkg.startswith(os.path.join(work, "venv") + os.sep), f"auv_gym imported from {pkg}, not the venv"
assert auv_gym.__version__ == version, (auv_gym.__version__, version)
for entry in sys.path:
    e = os.path.realpath(entry or os.getcwd())
    assert not (e == root or e.startswith(root + os.sep)), f"the checkout is on sys.path: {entry}"
    assert not os.path.isfile(os.path.join(e, "auv_gym", "__init__.py")) or e.startswith(work), \
        f"another auv_gym on sys.path: {entry}"
for name in agents.names():
    assert os.path.realpath(agents.path(name)).startswith(pkg + os.sep)
print(f"auv_gym {auv_gym.__version__} from {pkg}; {len(agents.names())} shipped agents")
EOF

step "auv-gym bench --episodes 2"
auv-gym bench --episodes 2 --no-progress --out "$WORK/bench" > "$WORK/bench.log"
tail -n 1 "$WORK/bench.log"
python - "$WORK/bench/results.json" <<'EOF'
import json, sys
from auv_gym import agents
res = json.load(open(sys.argv[1]))
missing = [n for n in agents.names() if n not in res["policies"]]
assert not missing, f"the scoreboard lacks the shipped agents {missing}"
assert len(agents.names()) == 25 and {"NFTSM", "NTSMC"} <= set(res["policies"]), res["policies"]
print(f"scoreboard: {len(res['policies'])} policies, every shipped agent among them")
EOF
for f in scores.png errors.png trajectories.png scoreboard.md; do [ -s "$WORK/bench/$f" ] || { echo "bench wrote no $f" >&2; exit 1; }; done

step "auv-gym train --algo ppo --timesteps 2048 (no --config)"
auv-gym train --algo ppo --timesteps 2048 --seed 0 --no-eval --no-progress --out "$WORK/train"
python - "$WORK/train/run.json" <<'EOF'
import json, sys
rec = json.load(open(sys.argv[1]))
assert rec["config_file"] == "auv_gym/configs/ppo.toml" and rec["timesteps"] >= 2048, rec
EOF
[ -s "$WORK/train/model.zip" ] && [ -s "$WORK/train/vecnormalize.pkl" ]

step "auv-gym reproduce"
auv-gym reproduce --out "$WORK/reproduce" | tail -n 1
for f in tables.json tables.md; do
  cmp "$WORK/reproduce/$f" "$ROOT/docs/reproduce/$f" || { echo "reproduce: $f differs from docs/reproduce/$f" >&2; exit 1; }
done
[ -s "$WORK/reproduce/case1_errors.png" ]

step "auv-gym robustness (3 points)"
auv-gym robustness --factor disturbance=0:2:3 --episodes 2 --no-progress --out "$WORK/robustness" | tail -n 1
python - "$WORK/robustness/robustness.json" <<'EOF'
import json, sys
study = json.load(open(sys.argv[1]))
values = study["factors"][0]["values"]
assert len(values) == 3 and len(study["rows"]) == 3 * len(study["policies"]), (values, len(study["rows"]))
EOF

step "passed"
