#!/usr/bin/env bash
# HTTP benchmark with wrk against a real server on loopback: GET of a stored
# analysis, and uploads of a 3,600-sample log. Usage: bench/http/run.sh BUILD_DIR
set -euo pipefail
build_dir=${1:-build}
swinglab="$build_dir/cli/swinglab"
work=$(mktemp -d)
trap 'kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true; rm -rf "$work"' EXIT

"$swinglab" simulate --case soft2 --seed 1 --channels t,mx,my,heading_ref -o "$work/log.csv"
"$swinglab" serve --port 0 --db "$work/bench.db" > "$work/server.out" 2> "$work/server.err" &
server_pid=$!
for _ in $(seq 100); do grep -q "listening on" "$work/server.out" 2>/dev/null && break; sleep 0.1; done
base=$(grep -o 'http://[^ ]*' "$work/server.out" | head -1)

curl -sf -X POST -H 'Content-Type: text/csv' --data-binary @"$work/log.csv" "$base/api/v1/logs" > /dev/null
for _ in $(seq 100); do
  [[ $(curl -s -o /dev/null -w '%{http_code}' "$base/api/v1/logs/1/analysis") == 200 ]] && break
  sleep 0.1
done

echo "== GET /api/v1/logs/1/analysis"
wrk -t2 -c8 -d10s --latency "$base/api/v1/logs/1/analysis"
echo "== POST /api/v1/logs (3,600 samples, each upload unique)"
SWINGLAB_BENCH_LOG="$work/log.csv" wrk -t2 -c4 -d10s --latency -s "$(dirname "$0")/upload.lua" "$base"
