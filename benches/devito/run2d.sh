#!/usr/bin/env bash
# Issue 20 goal 3's side-by-side benchmark in 2D: cspm-sweep's release binary
# against Devito (space order 2 and 4, both cores each) on the CAA pulse, to
# l_error 1e-2 and 1e-3. The venv as run.sh makes it (devito-venv in the cargo
# target directory, Devito pinned); CSPM_BIN overrides the binary (then nothing
# is built). Arguments go to compare2d.py (e.g. --rounds 3 --repeat 5).
set -euo pipefail
cd "$(dirname "$0")/../.."
target=${CARGO_TARGET_DIR:-target}
venv=$target/devito-venv
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import devito" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet "devito==4.8.23"
fi
if [ -z "${CSPM_BIN:-}" ]; then
  cargo build --release -p cspm --quiet
  CSPM_BIN=$target/release/cspm
fi
python3 benches/devito/compare2d.py "$CSPM_BIN" "$venv/bin/python" "$@"
