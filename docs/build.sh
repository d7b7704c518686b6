#!/usr/bin/env bash
# Builds the documentation site and runs its code examples.
#   bash docs/build.sh            HTML into docs/_build/html, then the doctests
# Warnings are errors (-W --keep-going, nitpicky): a broken reference, a bad docstring or a
# failing example exits non-zero. Needs the docs and sb3 extras: pip install -e ".[docs,sb3]".
set -euo pipefail
cd "$(dirname "$0")"
python3 -c "import sphinx, furo, myst_parser" 2>/dev/null || {
    echo "docs/build.sh: the docs extra is missing; install it with: pip install -e \".[docs]\"" >&2; exit 1; }
# the API pages document the SB3 adapter and the examples train with SB3
python3 -c "import stable_baselines3" 2>/dev/null || {
    echo "docs/build.sh: stable-baselines3 is missing; install it with: pip install -e \".[docs,sb3]\"" >&2; exit 1; }
# The HTML build reads every page afresh (-E: an incremental build would not repeat the warnings
# of unchanged pages); the doctest build reuses what it read.
OPTS=(-W --keep-going -n -q)
rc=0
echo "== docs: html"
python3 -m sphinx -b html -E "${OPTS[@]}" -d _build/doctrees . _build/html || rc=1
echo "== docs: doctest"
python3 -m sphinx -b doctest "${OPTS[@]}" -d _build/doctrees . _build/doctest || rc=1
if [ "$rc" -ne 0 ]; then
    echo "docs/build.sh: failed (warnings are errors; see above)" >&2
    exit 1
fi
echo "docs built: $(pwd)/_build/html/index.html"
