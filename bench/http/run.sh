#!/usr/bin/env bash
# HTTP benchmark with wrk against a real server on loopback, side by side with
# nginx serving the same bytes in the same run: GET of a stored analysis (the
# full document with its series, the figures alone, a revalidation with its
# tag, and gzip), then uploads of a 3,600-sample log.
# Usage: bench/http/run.sh BUILD_DIR [SECONDS] [CONNECTIONS]
# Needs wrk and nginx (scripts/install-deps.sh --bench).
set -euo pipefail
build_dir=${1:-build}
seconds=${2:-10}
connections=${3:-64}
swinglab="$build_dir/cli/swinglab"
work=$(mktemp -d)
server_pid=""
nginx_pid=""
cleanup() {
  for pid in $server_pid $nginx_pid; do kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
chmod 755 "$work"  # nginx's workers may run as another user

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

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

# The same bytes for nginx: what swinglab serves, saved as static files.
mkdir -p "$work/www" "$work/nginx"
curl -sf "$base/api/v1/logs/1/analysis?include=series" -o "$work/www/full.json"
curl -sf "$base/api/v1/logs/1/analysis" -o "$work/www/figures.json"
etag=$(curl -sfI "$base/api/v1/logs/1/analysis?include=series" | tr -d '\r' | sed -n 's/^[Ee][Tt][Aa][Gg]: //p')
chmod -R a+rX "$work/www"
nginx_port=$(free_port)
cat > "$work/nginx/nginx.conf" <<EOF
worker_processes 2;
pid $work/nginx/nginx.pid;
error_log $work/nginx/error.log;
events { worker_connections 1024; }
http {
  access_log off;
  sendfile on;
  tcp_nopush on;
  keepalive_requests 100000;
  client_body_temp_path $work/nginx/body;
  proxy_temp_path $work/nginx/proxy;
  fastcgi_temp_path $work/nginx/fastcgi;
  uwsgi_temp_path $work/nginx/uwsgi;
  scgi_temp_path $work/nginx/scgi;
  types { application/json json; }
  server { listen 127.0.0.1:$nginx_port; root $work/www; }
}
EOF
nginx -p "$work/nginx" -c "$work/nginx/nginx.conf" -g 'daemon off;' 2> "$work/nginx/stderr" &
nginx_pid=$!
for _ in $(seq 50); do curl -sf -o /dev/null "http://127.0.0.1:$nginx_port/full.json" && break; sleep 0.1; done

# "name req/s" per wrk run, for the ratio table at the end.
results="$work/results"
run() {
  local name=$1; shift
  echo "== $name"
  wrk -t2 -c"$connections" -d"${seconds}s" --latency "$@" | tee "$work/wrk.out"
  echo "$name $(awk '/^Requests\/sec/ {print $2}' "$work/wrk.out")" >> "$results"
}

echo "full document: $(stat -c %s "$work/www/full.json") bytes; figures alone: $(stat -c %s "$work/www/figures.json") bytes"
run swinglab-full "$base/api/v1/logs/1/analysis?include=series"
run nginx-full "http://127.0.0.1:$nginx_port/full.json"
run swinglab-figures "$base/api/v1/logs/1/analysis"
run nginx-figures "http://127.0.0.1:$nginx_port/figures.json"
run swinglab-304 -H "If-None-Match: $etag" "$base/api/v1/logs/1/analysis?include=series"
run swinglab-full-gzip -H "Accept-Encoding: gzip" "$base/api/v1/logs/1/analysis?include=series"

echo "== ratios (swinglab / nginx, same bytes, same run)"
awk '{rate[$1] = $2} END {
  printf "full document:  %.0f / %.0f req/s = %.2f\n", rate["swinglab-full"], rate["nginx-full"], rate["swinglab-full"] / rate["nginx-full"]
  printf "figures alone:  %.0f / %.0f req/s = %.2f\n", rate["swinglab-figures"], rate["nginx-figures"], rate["swinglab-figures"] / rate["nginx-figures"]
}' "$results"

echo "== POST /api/v1/logs (3,600 samples, each upload unique)"
SWINGLAB_BENCH_LOG="$work/log.csv" wrk -t2 -c4 -d"${seconds}s" --latency -s "$(dirname "$0")/upload.lua" "$base"
