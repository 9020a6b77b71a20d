#!/usr/bin/env bash
# Starts target/quick/cspm serve (under $CARGO_TARGET_DIR if set) on a free port
# with a fresh database, runs the dashboard browser test against it, stops the
# server. Screenshots go to artifacts/.
# Needs /usr/bin/chromium and `npm ci` done in tests/browser (.ci/run does both).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
# The quick profile's binary (README's commands and CI build it); CSPM_BIN picks
# another, e.g. target/release/cspm.
bin="${CSPM_BIN:-${CARGO_TARGET_DIR:-target}/quick/cspm}"
if [ ! -x "$bin" ]; then
  echo "no $bin: run cargo build --profile quick (or cargo test --profile quick --workspace --all-features) first"; exit 1
fi
tmp=$(mktemp -d)
log="$tmp/serve.log"
"$bin" serve --port 0 --workers 2 --database "$tmp/b.db" 2>"$log" &
server=$!
cleanup() {
  kill "$server" 2>/dev/null || true
  wait "$server" 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT
url=""
for _ in $(seq 1 300); do
  url=$(grep -o 'listening on http://[^ ]*' "$log" | head -n1 | sed 's/^listening on //' || true)
  [ -n "$url" ] && break
  if ! kill -0 "$server" 2>/dev/null; then break; fi
  sleep 0.1
done
if [ -z "$url" ]; then
  echo "cspm serve did not report its address:"; cat "$log"; exit 1
fi
echo "dashboard at $url"
status=0
node tests/browser/dashboard.test.js "$url" "$root/artifacts" || status=$?
if [ "$status" -ne 0 ]; then echo "--- server log"; tail -n 50 "$log"; fi
exit "$status"
