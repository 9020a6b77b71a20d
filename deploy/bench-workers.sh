#!/usr/bin/env bash
# Jobs per second with 1, 2 and 3 `cspm worker` processes (one job at a time each)
# on PostgreSQL and on SQLite, for cheap and for expensive jobs (BENCHMARKS.md).
# Usage: deploy/bench-workers.sh CSPM_BINARY POSTGRES_URL
# (CSPM_BINARY built with `--features postgres`: cargo build --release --features postgres)
# Each run gets a fresh schema (PostgreSQL) or file (SQLite): jobs with a result
# already stored would be reused, not run. Only 127.0.0.1 is contacted.
set -euo pipefail
cspm=$1 pg=$2
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
export RUST_LOG=warn,cspm::serve=info

# 400 points of the pulse at dx 0.1; t_end 0.001 s (a few dozen steps: the queue's
# round trips dominate) or 0.25 s (the paper's; the solver dominates, ~10-70 ms).
body() {
  python3 - "$1" <<'PY'
import json, sys
n = 200 if sys.argv[1] == "0.001" else 50
cfl = [round(0.05 + 0.45 * i / n, 6) for i in range(n)]
print(json.dumps({"name": "bench", "case": "pulse",
  "scene": {"numerics": {"dx": 0.1, "t_end": float(sys.argv[1])}, "output": {"times": [float(sys.argv[1])]}},
  "grid": {"cfl": cfl, "method": ["cspm", "sph"]}}))
PY
}

run() { # backend t_end processes
  local db
  if [ "$1" = postgres ]; then
    local schema="bench_$$_$RANDOM"
    psql -q "$pg" -c "CREATE SCHEMA $schema"
    db="$pg?options=-c%20search_path%3D$schema"
  else
    db="$work/bench-$RANDOM.db"
  fi
  local log="$work/api-$1-$2-$3.log"
  "$cspm" serve --no-workers --port 0 --database "$db" 2>"$log" &
  local api_pid=$!
  local url=""
  for _ in $(seq 300); do
    url=$(grep -o 'http://[0-9.:]*' "$log" 2>/dev/null | head -n 1 || true)
    [ -n "$url" ] && break
    sleep 0.1
  done
  local id
  id=$(body "$2" | curl -sS -X POST "$url/v1/sweeps" -H 'content-type: application/json' -d @- |
    python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
  local start pids=()
  start=$(date +%s.%N)
  for _ in $(seq "$3"); do
    "$cspm" worker --workers 1 --database "$db" 2>/dev/null &
    pids+=($!)
  done
  until curl -sS "$url/v1/sweeps/$id" | python3 -c 'import json,sys; sys.exit(0 if json.load(sys.stdin)["finished"] else 1)'; do
    sleep 0.02
  done
  local end total
  end=$(date +%s.%N)
  total=$(curl -sS "$url/v1/sweeps/$id" | python3 -c 'import json,sys; print(json.load(sys.stdin)["total"])')
  kill -TERM "${pids[@]}" "$api_pid"
  wait "${pids[@]}" "$api_pid" 2>/dev/null || true
  python3 -c "import sys; t=$end-$start; print(f'| $1 | $2 | $3 | {$total} | {t:.2f} | {$total/t:.0f} |')"
}

echo "| backend | t_end (s) | worker processes | jobs | wall (s) | jobs/s |"
echo "|---|---|---|---|---|---|"
for t_end in 0.001 0.25; do
  for backend in postgres sqlite; do
    for n in 1 2 3; do run "$backend" "$t_end" "$n"; done
  done
done
