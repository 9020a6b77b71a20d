#!/usr/bin/env bash
# Issue 20's side-by-side benchmark: cspm-sweep's release binary against Devito on
# the Table 1 pulse. Makes its own Python environment (devito-venv in the cargo
# target directory, Devito pinned) on first use; never part of the test suite.
# Arguments go to compare.py (e.g. --quick, --repeat 5, --table1). Run it on a
# quiet machine: both sides are timed. Honours CARGO_TARGET_DIR (default target/).
set -euo pipefail
cd "$(dirname "$0")/../.."
target=${CARGO_TARGET_DIR:-target}
venv=$target/devito-venv
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import devito" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet "devito==4.8.23"
fi
# `--2d` first: the 2D comparison (compare2d.py, run2d.sh). CSPM_BIN names a
# binary to time instead of building the release one.
compare=benches/devito/compare.py
if [ "${1:-}" = "--2d" ]; then
  compare=benches/devito/compare2d.py
  shift
fi
if [ -z "${CSPM_BIN:-}" ]; then
  cargo build --release -p cspm --quiet
  CSPM_BIN=$target/release/cspm
fi
python3 "$compare" "$CSPM_BIN" "$venv/bin/python" "$@"
