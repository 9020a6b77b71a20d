#!/usr/bin/env bash
# Issue 20 goal 3's side-by-side benchmark in 2D: cspm-sweep's release binary
# against Devito (space order 2 and 4, both cores each) on the CAA pulse, to
# l_error 1e-2 and 1e-3: run.sh with its venv, building and CSPM_BIN, on
# compare2d.py. Arguments go to compare2d.py (e.g. --rounds 3 --repeat 5).
set -euo pipefail
exec bash "$(dirname "$0")/run.sh" --2d "$@"
