#!/usr/bin/env bash
# Peak memory of the server while it takes large uploads: a log of SAMPLES
# rows of seven channels (about 90 bytes a row, as `simulate` writes them) is
# uploaded COUNT times at once, each copy made unique by a comment line so that
# each is parsed and stored, once with bodies spooled to a temporary file (the default)
# and once held in memory (--spool-threshold at the body limit). The sensor
# does not turn, so each queued analysis is refused at once and the peak is the
# upload path's: body, parse, hash and insert. Peak RSS from /usr/bin/time -v,
# peak anonymous memory (RssAnon) sampled from /proc.
# Usage: bench/memory/upload_rss.sh BUILD_DIR [SAMPLES] [COUNT]
set -euo pipefail
build_dir=${1:-build}
samples=${2:-600000}
count=${3:-4}
swinglab="$build_dir/cli/swinglab"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

python3 - "$samples" > "$work/log.csv" <<'PY'
import random, sys
random.seed(1)
out = sys.stdout
out.write("t,mx,my,mz,heading_ref,pitch,roll\n")
for i in range(int(sys.argv[1])):
    g = random.gauss
    out.write(f"{i * 0.02:.2f},{215.0 + g(0, 1):.12g},{-3.0 + g(0, 1):.12g},{-410.0 + g(0, 1):.12g},"
              f"{g(0, 0.1):.12g},{g(0, 0.3):.12g},{g(0, 0.3):.12g}\n")
PY
size=$(stat -c %s "$work/log.csv")
echo "log: $samples samples, $size bytes"

run() {
  local label=$1
  shift
  rm -f "$work/bench.db"*
  /usr/bin/time -v "$swinglab" serve --port 0 --db "$work/bench.db" --body-limit 200000000 "$@" \
    > "$work/server.out" 2> "$work/server.err" &
  local pid=$!
  for _ in $(seq 100); do grep -q "listening on" "$work/server.out" 2>/dev/null && break; sleep 0.1; done
  local base
  base=$(grep -o 'http://[^ ]*' "$work/server.out" | head -1)
  local serve_pid
  serve_pid=$(pgrep -P "$pid")
  for i in $(seq "$count"); do
    { cat "$work/log.csv"; echo "# copy $i"; } > "$work/upload-$i.csv"
  done
  # Peak anonymous memory (heap: what the kernel cannot drop, unlike the clean
  # file pages of a spooled body's map), sampled every 20 ms.
  (while kill -0 "$serve_pid" 2>/dev/null; do
     sed -n 's/^RssAnon:[[:space:]]*\([0-9]*\) kB/\1/p' "/proc/$serve_pid/status" 2>/dev/null
     sleep 0.02
   done) > "$work/anon.txt" &
  local sampler=$!
  local start=$SECONDS
  # All at once, as several field engineers or a fleet script would.
  local curls=()
  for i in $(seq "$count"); do
    curl -sf -o /dev/null -X POST -H 'Content-Type: text/csv' --data-binary @"$work/upload-$i.csv" "$base/api/v1/logs" &
    curls+=($!)
  done
  wait "${curls[@]}" || echo "an upload failed" >&2
  local took=$((SECONDS - start))
  # Stop serve, the child of time, so that time reports on it.
  kill -TERM "$serve_pid" || true
  wait "$pid" || true
  wait "$sampler" 2>/dev/null || true
  local anon_peak
  anon_peak=$(sort -n "$work/anon.txt" | tail -1)
  local rss
  rss=$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$work/server.err")
  local stored
  stored=$(sqlite3 "$work/bench.db" "SELECT count(*) FROM logs")
  echo "$label: $count concurrent uploads ($stored stored) in ${took} s, peak RSS $((rss / 1024)) MB," \
    "peak anonymous $((anon_peak / 1024)) MB"
}

run "spooled (default --spool-threshold)"
run "in memory (--spool-threshold 200000000)" --spool-threshold 200000000
