#!/usr/bin/env bash
# The whole test suite: builds and installs the package (Rust extension via maturin, Python
# dependencies from PyPI), then runs every lint gate, the docs build with its doctests, the Rust
# tests, the Python tests and the wheel job.
# Usage: bash tests/run_all.sh   (from a fresh clone; idempotent)
set -euo pipefail
cd "$(dirname "$0")/.."
export PIP_DISABLE_PIP_VERSION_CHECK=1

echo "== install (maturin build of rust/py + Python deps)"
python3 -m pip install --quiet -e ".[test,docs,ray]"

echo "== lint"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
# the Rust API docs: a broken intra-doc link (a unit such as [m] read as one) is an error
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
python3 -m ruff check .
python3 -m mypy auv_gym
python3 -m mypy.stubtest auv_gym._core

echo "== docs (Sphinx, warnings as errors, and the pages' doctests)"
bash docs/build.sh

echo "== rust tests"
cargo test --workspace --release

echo "== loom model of the thread pool's hand-off (own target dir: --cfg loom rebuilds everything)"
RUSTFLAGS="--cfg loom" CARGO_TARGET_DIR=target/loom cargo test --release -p auv_core --lib parallel::loom_model

echo "== python tests"
python3 -m pytest -q tests

echo "== wheel job (the wheel alone, in a fresh virtual environment outside the checkout)"
bash tests/wheel_job.sh
