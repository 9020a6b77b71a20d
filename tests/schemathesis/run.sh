#!/usr/bin/env bash
# Schemathesis (property-based tests generated from /openapi.json) against a real
# `cspm serve` (issue 21 item 8): every check, zero failures. Schemathesis is a
# Python package; it is installed into a virtual environment under target/ (kept
# between runs, never system-wide). Bounded by SCHEMATHESIS_MAX_TIME (default 60 s).
#
#   bash tests/schemathesis/run.sh            # after cargo build --profile quick
#   CSPM_BIN=target/release/cspm SCHEMATHESIS_SEED=123 bash tests/schemathesis/run.sh
set -euo pipefail
cd "$(dirname "$0")/../.."

bin=${CSPM_BIN:-target/quick/cspm}
venv=${SCHEMATHESIS_VENV:-target/schemathesis-venv}
version=4.32.5
if ! "$venv/bin/schemathesis" --version 2>/dev/null | grep -q "version $version"; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check "schemathesis==$version"
fi

tmp=$(mktemp -d /tmp/cspm-schemathesis.XXXXXX)
server=""
cleanup() {
  if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT

# One worker on small limits: the sweeps schemathesis submits run, so results,
# convergence and stability bodies are real ones, yet each stays cheap (at most 20
# points of 2e7 particle-steps, a fraction of a second each).
CSPM_LIMITS_MAX_SWEEP_POINTS=20 CSPM_LIMITS_MAX_PARTICLE_STEPS=20000000 \
  "$bin" serve --port 0 --database "$tmp/cspm.db" --workers 1 2>"$tmp/serve.log" &
server=$!
url=""
for _ in $(seq 1 200); do
  url=$(grep -o 'listening on http://[0-9.:]*' "$tmp/serve.log" | head -n 1 | sed 's/listening on //' || true)
  [ -n "$url" ] && break
  if ! kill -0 "$server" 2>/dev/null; then cat "$tmp/serve.log"; exit 1; fi
  sleep 0.1
done
[ -n "$url" ] || { echo "cspm serve did not say where it listens"; cat "$tmp/serve.log"; exit 1; }

# The sweeps the config's operations read (ids 1 and 2 on this fresh database).
for body in \
  '{"name": "seed grid", "case": "pulse", "scene": {"numerics": {"t_end": 0.01}}, "grid": {"dx": [0.1, 0.2, 0.4], "method": ["cspm", "sph"]}}' \
  '{"name": "seed search", "case": "pulse", "scene": {"numerics": {"t_end": 0.01}}, "grid": {"h_ratio": [1.0, 2.0]}, "search": {"key": "cfl", "lo": 0.1, "hi": 4.5, "tol": 0.5}}'; do
  curl -sS --fail -o /dev/null -X POST "$url/v1/sweeps" -H 'content-type: application/json' -d "$body"
done

seed=()
if [ -n "${SCHEMATHESIS_SEED:-}" ]; then seed=(--seed "$SCHEMATHESIS_SEED"); fi
status=0
# Run from the temporary folder: schemathesis keeps its cache (.schemathesis/) in
# the current one. One worker: with two, hypothesis's lambda descriptions parse
# source concurrently and CPython 3.11's ast raised "AST constructor recursion depth
# mismatch" inside schemathesis once (a runtime error of the tool, not a finding).
config=$PWD/tests/schemathesis/schemathesis.toml
st=$PWD/$venv/bin/schemathesis
case "$venv" in /*) st=$venv/bin/schemathesis ;; esac
(cd "$tmp" && "$st" --config-file "$config" --no-color \
  run "$url/openapi.json" --checks all --workers 1 \
  --max-time "${SCHEMATHESIS_MAX_TIME:-60}" "${seed[@]}") || status=$?
if grep -q "panicked" "$tmp/serve.log"; then
  echo "the server panicked:"; grep -A5 "panicked" "$tmp/serve.log"; status=1
fi
exit "$status"
