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
cargo build --release -p cspm --quiet
python3 benches/devito/compare.py "$target/release/cspm" "$venv/bin/python" "$@"
