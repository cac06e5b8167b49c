#!/usr/bin/env bash
# test/deploy/run.sh BUILD_DIR
#
# Runs deploy/nginx.conf for real: two `swinglab serve` processes on loopback
# ports share one archive (a fresh database in the PostgreSQL cluster of
# SWINGLAB_TEST_POSTGRES_URL when that is set, otherwise one SQLite file), and
# an nginx of its own (a temporary prefix, no system paths, a free loopback
# port: a system nginx on port 80 is neither used nor disturbed) balances them.
# Through nginx it uploads logs, checks that both servers answered, that the
# logs are listed and come back byte for byte, that swinglab (not nginx)
# compresses, that the upload limits of nginx and swinglab agree, that a
# browser's same-origin upload passes swinglab's cross-site check, and that
# with one server killed (SIGKILL) requests still succeed (proxy_next_upstream).
# Prints PASS/FAIL lines; exits non-zero when a check failed. Everything it
# started or created is removed when it ends, however it ends.
set -euo pipefail

if (($# != 1)); then
  echo "usage: $0 BUILD_DIR" >&2
  exit 2
fi
build_dir=$(cd "$1" && pwd)
repo=$(cd "$(dirname "$0")/../.." && pwd)
swinglab=$build_dir/cli/swinglab
nginx_bin=${NGINX:-$(command -v nginx || echo /usr/sbin/nginx)}
[[ -x $swinglab ]] || { echo "FAIL: no $swinglab (build first)"; exit 1; }
[[ -x $nginx_bin ]] || { echo "FAIL: no nginx (scripts/install-deps.sh --test)"; exit 1; }

work=$(mktemp -d "${TMPDIR:-/tmp}/swinglab-deploy.XXXXXX")
server_pids=()
nginx_pid=
pg_admin_url=
pg_database=

cleanup() {
  local status=$?
  set +e
  [[ -n $nginx_pid ]] && kill "$nginx_pid" 2>/dev/null
  for pid in "${server_pids[@]}"; do kill "$pid" 2>/dev/null; done
  [[ -n $nginx_pid ]] && wait "$nginx_pid" 2>/dev/null
  for pid in "${server_pids[@]}"; do wait "$pid" 2>/dev/null; done
  if [[ -n $pg_database ]]; then
    psql -q -X "$pg_admin_url" -c "DROP DATABASE IF EXISTS $pg_database" >/dev/null 2>&1 ||
      echo "warning: could not drop database $pg_database" >&2
  fi
  if ((status != 0)) && [[ -d $work ]]; then
    for f in "$work"/server-*.err "$work"/nginx/error.log; do
      [[ -s $f ]] && { echo "--- last lines of $(basename "$f")"; tail -n 20 "$f"; }
    done
  fi
  rm -rf "$work"
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP

failures=0
pass() { echo "PASS: $*"; }
fail() {
  echo "FAIL: $*"
  failures=$((failures + 1))
}
# A check that the later ones depend on: stop at once when it fails.
must() { "$@" || { echo "FAIL: giving up"; exit 1; }; }

free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# The archive the two servers share.
if [[ -n ${SWINGLAB_TEST_POSTGRES_URL:-} ]]; then
  pg_admin_url=$SWINGLAB_TEST_POSTGRES_URL
  pg_database=swinglab_deploy_$$
  psql -q -X -v ON_ERROR_STOP=1 "$pg_admin_url" -c "CREATE DATABASE $pg_database" >/dev/null
  url_path=${pg_admin_url%%\?*}
  db=${url_path%/*}/$pg_database${pg_admin_url#"$url_path"}
  echo "archive: PostgreSQL database $pg_database"
else
  db=$work/swinglab.db
  echo "archive: SQLite file shared by both servers"
fi

# Two servers, started together (the migrations run once, under a lock).
start_server() {
  local n=$1
  "$swinglab" serve --address 127.0.0.1 --port 0 --db "$db" --workers 1 --io-threads 2 \
    --handler-threads 2 --read-timeout 300 >"$work/server-$n.out" 2>"$work/server-$n.err" &
  server_pids+=($!)
}
wait_listening() {
  local n=$1 line
  for _ in $(seq 200); do
    line=$(grep -o 'listening on http://[0-9.]*:[0-9]*' "$work/server-$n.out" 2>/dev/null || true)
    if [[ -n $line ]]; then
      echo "${line##*:}"
      return 0
    fi
    kill -0 "${server_pids[n - 1]}" 2>/dev/null || break
    sleep 0.05
  done
  return 1
}
start_server 1
start_server 2
if ! port1=$(wait_listening 1) || ! port2=$(wait_listening 2); then
  must fail "both servers start on one archive"
fi
pass "two servers started on one archive (ports $port1 and $port2)"

# nginx in a prefix of its own, with deploy/nginx.conf filled in and included
# from an http block like Debian's (gzip on, which the site turns off).
prefix=$work/nginx
mkdir -p "$prefix/conf"
lb_port=$(free_port)
sed -e "s/\${SWINGLAB_LISTEN}/127.0.0.1:$lb_port/" \
  -e "s/\${SWINGLAB_UPSTREAM_1}/127.0.0.1:$port1/" \
  -e "s/\${SWINGLAB_UPSTREAM_2}/127.0.0.1:$port2/" \
  "$repo/deploy/nginx.conf" >"$prefix/conf/swinglab.conf"
if grep -n 'SWINGLAB_[A-Z0-9_]*}' "$prefix/conf/swinglab.conf"; then
  must fail "every placeholder of deploy/nginx.conf filled in"
fi
user_line=
if (($(id -u) == 0)); then
  # As root, nginx's workers would become Debian's www-data; nobody needs only
  # to reach the prefix, whose temporary folders nginx creates for it.
  user_line="user nobody nogroup;"
  chmod 0755 "$work" "$prefix"
fi
cat >"$prefix/conf/nginx.conf" <<EOF
$user_line
daemon off;
worker_processes 2;
pid $prefix/nginx.pid;
error_log $prefix/error.log warn;
events { worker_connections 256; }
http {
  access_log $prefix/access.log;
  client_body_temp_path $prefix/client_body;
  proxy_temp_path $prefix/proxy;
  fastcgi_temp_path $prefix/fastcgi;
  uwsgi_temp_path $prefix/uwsgi;
  scgi_temp_path $prefix/scgi;
  default_type application/octet-stream;
  gzip on;
  gzip_proxied any;
  gzip_types application/json text/plain;
  include swinglab.conf;
}
EOF
must "$nginx_bin" -t -q -p "$prefix" -c conf/nginx.conf -e "$prefix/error.log"
"$nginx_bin" -p "$prefix" -c conf/nginx.conf -e "$prefix/error.log" &
nginx_pid=$!
lb=http://127.0.0.1:$lb_port
for _ in $(seq 100); do
  curl -fs -o /dev/null "$lb/healthz" && break
  kill -0 "$nginx_pid" 2>/dev/null || break
  sleep 0.05
done
if curl -fs -o /dev/null "$lb/healthz"; then
  pass "nginx answers on $lb"
else
  must fail "nginx answers on $lb"
fi

# curl through nginx: prints the status; the body goes to $work/body, the
# headers to $work/headers.
request() {
  curl -s -o "$work/body" -D "$work/headers" -w '%{http_code}' "$@" || echo 000
}
header() { grep -i "^$1:" "$work/headers" | head -n 1 | cut -d' ' -f2- | tr -d '\r'; }
json_field() { python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))[sys.argv[2]][sys.argv[3]])' "$work/body" "$@"; }
server_lines() { grep -c "$2" "$work/server-$1.err" || true; }

# Uploads: distinct logs (another seed, other bytes), one of them a few MB so
# it is spooled, as the raw body the way fleet tools send it.
ids=()
files=()
upload() {
  local file=$1 status
  status=$(request -H 'Content-Type: text/csv' --data-binary "@$file" "$lb/api/v1/logs?file_name=$(basename "$file")")
  if [[ $status == 201 ]]; then
    ids+=("$(json_field log id)")
    files+=("$file")
    return 0
  fi
  echo "upload of $(basename "$file"): HTTP $status: $(head -c 300 "$work/body")"
  return 1
}
for seed in 1 2 3 4 5; do
  "$swinglab" simulate --case soft1 --seed "$seed" -o "$work/soft1-$seed.csv"
done
"$swinglab" simulate --case hard1 --seed 9 --samples 40000 -o "$work/hard1-large.csv"
uploaded=0
for f in "$work"/soft1-*.csv "$work/hard1-large.csv"; do upload "$f" && uploaded=$((uploaded + 1)); done
if ((uploaded == 6)); then
  pass "6 logs uploaded through nginx (201), one of $(stat -c %s "$work/hard1-large.csv") bytes"
else
  fail "6 logs uploaded through nginx: $uploaded were"
fi

a=$(server_lines 1 '^POST /api/v1/logs 201')
b=$(server_lines 2 '^POST /api/v1/logs 201')
if ((a > 0 && b > 0)); then
  pass "both servers stored uploads (server 1: $a, server 2: $b)"
else
  fail "both servers stored uploads (server 1: $a, server 2: $b)"
fi

status=$(request "$lb/api/v1/logs?limit=100")
listed=$(python3 -c 'import json, sys; print(" ".join(str(i["id"]) for i in json.load(open(sys.argv[1]))["items"]))' \
  "$work/body" 2>/dev/null || true)
missing=0
for id in "${ids[@]}"; do [[ " $listed " == *" $id "* ]] || missing=$((missing + 1)); done
if [[ $status == 200 ]] && ((${#ids[@]} > 0 && missing == 0)); then
  pass "every uploaded log listed through nginx (ids ${ids[*]})"
else
  fail "every uploaded log listed through nginx: HTTP $status, ${missing} of ${#ids[@]} missing (listed: $listed)"
fi

download_all() {
  local what=$1 bad=0 i
  for i in "${!ids[@]}"; do
    status=$(request "$lb/api/v1/logs/${ids[i]}/raw")
    if [[ $status != 200 ]] || ! cmp -s "$work/body" "${files[i]}"; then
      echo "log ${ids[i]}: HTTP $status, $(stat -c %s "$work/body") bytes for $(stat -c %s "${files[i]}")"
      bad=$((bad + 1))
    fi
  done
  if ((${#ids[@]} > 0 && bad == 0)); then
    pass "$what: every log downloaded through nginx byte for byte"
  else
    fail "$what: $bad of ${#ids[@]} downloads differ from the uploaded file"
  fi
}
download_all "both servers up"
a=$(server_lines 1 '^GET /api/v1/logs/[0-9]*/raw 200')
b=$(server_lines 2 '^GET /api/v1/logs/[0-9]*/raw 200')
if ((a > 0 && b > 0)); then
  pass "both servers served downloads of the shared archive (server 1: $a, server 2: $b)"
else
  fail "both servers served downloads of the shared archive (server 1: $a, server 2: $b)"
fi

# Compression is swinglab's: its gzip form of the web UI's page, tagged
# "-gzip", reaches the client and revalidates (304); a small JSON answer, which
# swinglab leaves alone, is not compressed by nginx although the http block
# says gzip on for JSON.
status=$(request -H 'Accept-Encoding: gzip' "$lb/")
etag=$(header etag)
if [[ $status == 200 && $(header content-encoding) == gzip && $etag == *-gzip\" ]]; then
  pass "the web UI's page is gzip from swinglab (ETag $etag)"
else
  fail "the web UI's page is gzip from swinglab: HTTP $status, Content-Encoding '$(header content-encoding)', ETag '$etag'"
fi
status=$(request -H 'Accept-Encoding: gzip' -H "If-None-Match: $etag" "$lb/")
if [[ $status == 304 ]]; then
  pass "its tag revalidates through nginx (304)"
else
  fail "its tag revalidates through nginx: HTTP $status (want 304)"
fi
status=$(request -H 'Accept-Encoding: gzip' "$lb/healthz")
if [[ $status == 200 && -z $(header content-encoding) ]]; then
  pass "nginx does not compress what swinglab sends uncompressed"
else
  fail "nginx does not compress what swinglab sends uncompressed: HTTP $status, Content-Encoding '$(header content-encoding)'"
fi

# The Host header keeps the port: a browser's same-origin upload passes
# swinglab's cross-site check, another origin's is still refused.
"$swinglab" simulate --case soft1 --seed 21 -o "$work/browser.csv"
status=$(request -H 'Content-Type: text/csv' -H "Origin: $lb" -H 'Sec-Fetch-Site: same-origin' \
  --data-binary "@$work/browser.csv" "$lb/api/v1/logs?file_name=browser.csv")
other=$(request -H 'Content-Type: text/csv' -H "Origin: http://127.0.0.1:1" \
  --data-binary "@$work/browser.csv" "$lb/api/v1/logs?file_name=browser.csv")
if [[ $status == 201 && $other == 403 ]]; then
  pass "same-origin browser upload accepted (201), other origin refused (403)"
else
  fail "same-origin browser upload accepted: HTTP $status (want 201); other origin: HTTP $other (want 403)"
fi

# Upload limits: a body of exactly swinglab's limit passes nginx and is judged
# by a server (422: not a log), unbuffered; one byte more is nginx's 413.
limit=$((64 * 1024 * 1024 + 64 * 1024))
head -c "$limit" /dev/zero >"$work/limit.bin"
before=$(($(server_lines 1 '^POST /api/v1/logs 422') + $(server_lines 2 '^POST /api/v1/logs 422')))
status=$(request -H 'Content-Type: application/octet-stream' --data-binary "@$work/limit.bin" "$lb/api/v1/logs")
after=$(($(server_lines 1 '^POST /api/v1/logs 422') + $(server_lines 2 '^POST /api/v1/logs 422')))
if [[ $status == 422 ]] && ((after == before + 1)); then
  pass "a body of $limit bytes reaches a server (422 from swinglab)"
else
  fail "a body of $limit bytes reaches a server: HTTP $status (want 422 from swinglab)"
fi
if grep -q 'client request body is buffered to a temporary file' "$prefix/error.log"; then
  fail "uploads are streamed to the server, not buffered by nginx"
else
  pass "uploads are streamed to the server, not buffered by nginx"
fi
head -c 1 /dev/zero >>"$work/limit.bin"
before=$(($(server_lines 1 ' 413 ') + $(server_lines 2 ' 413 ')))
status=$(request -H 'Content-Type: application/octet-stream' --data-binary "@$work/limit.bin" "$lb/api/v1/logs")
after=$(($(server_lines 1 ' 413 ') + $(server_lines 2 ' 413 ')))
if [[ $status == 413 ]] && ((after == before)); then
  pass "a body of $((limit + 1)) bytes is refused by nginx (413)"
else
  fail "a body of $((limit + 1)) bytes is refused by nginx: HTTP $status (want 413 from nginx)"
fi
rm -f "$work/limit.bin"

# Failover: server 1 killed outright; nginx finds the refused port, marks the
# server failed and sends every request to server 2.
kill -KILL "${server_pids[0]}"
wait "${server_pids[0]}" 2>/dev/null || true
ok=0
for _ in 1 2 3 4 5 6; do
  [[ $(request "$lb/api/v1/logs?limit=100") == 200 ]] && ok=$((ok + 1))
done
if ((ok == 6)); then
  pass "server 1 killed: 6 of 6 list requests through nginx succeed"
else
  fail "server 1 killed: $ok of 6 list requests through nginx succeed"
fi
ok=0
for seed in 31 32 33; do
  "$swinglab" simulate --case soft1 --seed "$seed" -o "$work/after-$seed.csv"
  upload "$work/after-$seed.csv" && ok=$((ok + 1))
done
if ((ok == 3)); then
  pass "server 1 killed: 3 of 3 uploads through nginx succeed"
else
  fail "server 1 killed: $ok of 3 uploads through nginx succeed"
fi
download_all "server 1 killed"

if ((failures > 0)); then
  echo "FAIL: test/deploy: $failures check(s) failed"
  exit 1
fi
echo "PASS: test/deploy: every check passed"
