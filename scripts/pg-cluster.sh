#!/usr/bin/env bash
# A throw-away PostgreSQL 15 cluster for the swinglab tests.
#
#   scripts/pg-cluster.sh start DIR   creates a cluster in DIR (a new or empty
#                                     directory), starts it and prints its libpq
#                                     URL, the only line on stdout
#   scripts/pg-cluster.sh stop DIR    stops it and removes DIR
#
# The server listens on a Unix socket in DIR only (no TCP), trusts every local
# connection, and runs with the C locale and UTF-8. It is meant to be thrown
# away: fsync, full-page writes and synchronous commit are off, so a crash can
# lose or corrupt its data. Several clusters, each in its own DIR, can run at
# the same time. The tests connect as role swinglab, which owns the database
# swinglab_test and may create databases; the superuser is postgres.
#
# The server must not run as root: as root, initdb and pg_ctl run as the user
# postgres (created by Debian's postgresql package) or, without it, as a
# system user swinglab-test created on first use. PG_BINDIR overrides where
# the server binaries are (Debian keeps initdb off PATH).
set -euo pipefail

bindir=${PG_BINDIR:-/usr/lib/postgresql/15/bin}
database=swinglab_test
role=swinglab
superuser=postgres
# Written first into DIR by start: stop removes only a DIR that has it.
marker=.swinglab-pg-cluster

usage() {
  echo "usage: $0 start|stop DIR" >&2
  exit 2
}

die() {
  echo "pg-cluster: $*" >&2
  exit 1
}

(($# == 2)) || usage
command=$1
dir=$2
[[ -n "$dir" ]] || usage

# The user the server runs as; empty = the current user.
run_user=""
# As root, picks the user the server will run as, creating it if need be.
pick_run_user() {
  [[ $(id -u) -eq 0 ]] || return 0
  if id -u postgres >/dev/null 2>&1; then
    run_user=postgres
  else
    run_user=swinglab-test
    # Another start may be creating it at the same time.
    id -u "$run_user" >/dev/null 2>&1 ||
      useradd --system --user-group --no-create-home --home-dir /nonexistent \
        --shell /usr/sbin/nologin "$run_user" 2>/dev/null ||
      id -u "$run_user" >/dev/null 2>&1 || die "cannot create the system user $run_user"
  fi
}

# Runs a command as the server's user, from /, which that user can always enter.
as_server() {
  if [[ -n "$run_user" ]]; then
    (cd / && runuser -u "$run_user" -- "$@")
  else
    (cd / && "$@")
  fi
}

# Percent-encodes a value for a URL's query string.
url_encode() {
  local LC_ALL=C s=$1 out="" c i
  for ((i = 0; i < ${#s}; i++)); do
    c=${s:i:1}
    case "$c" in
      [A-Za-z0-9/._~-]) out+=$c ;;
      *) out+=$(printf '%%%02X' "'$c") ;;
    esac
  done
  printf '%s' "$out"
}

# Prints the server's log and initdb's output to stderr (after a failure).
show_logs() {
  local f
  for f in "$dir/initdb.log" "$dir/server.log"; do
    [[ -s "$f" ]] || continue
    echo "--- $f" >&2
    tail -n 50 "$f" >&2
  done
}

start() {
  [[ -x "$bindir/initdb" ]] || die "no initdb in $bindir (install the postgresql package or set PG_BINDIR)"
  mkdir -p -- "$dir"
  dir=$(cd -- "$dir" && pwd -P)
  [[ -z "$(ls -A -- "$dir")" ]] || die "$dir is not empty"
  : >"$dir/$marker"
  pick_run_user
  # The socket path must fit in sockaddr_un (107 bytes).
  ((${#dir} + 16 <= 107)) || die "$dir is too long a path for a Unix socket"
  if [[ -n "$run_user" ]]; then
    chown "$run_user": "$dir"
    # Other users (the tests) reach the socket; the data directory stays 0700.
    chmod 0755 "$dir"
    as_server test -w "$dir" -a -x "$dir" ||
      die "$dir must be reachable and writable by the user $run_user (is a parent directory private?)"
  fi

  local data=$dir/data
  if ! as_server "$bindir/initdb" --pgdata="$data" --username="$superuser" --auth=trust \
    --locale=C --encoding=UTF8 --no-sync >"$dir/initdb.log" 2>&1; then
    show_logs
    die "initdb failed"
  fi
  # A throw-away cluster: durability is traded for speed.
  as_server tee -a "$data/postgresql.conf" >/dev/null <<EOF

# swinglab test cluster (scripts/pg-cluster.sh): throw-away, not crash-safe.
listen_addresses = ''
unix_socket_directories = '$dir'
max_connections = 200
fsync = off
full_page_writes = off
synchronous_commit = off
EOF
  if ! as_server "$bindir/pg_ctl" --pgdata="$data" --log="$dir/server.log" \
    --wait --timeout=60 --silent start >/dev/null 2>&1; then
    show_logs
    as_server "$bindir/pg_ctl" --pgdata="$data" --mode=immediate --silent stop >/dev/null 2>&1 || true
    die "the server did not start"
  fi
  if ! "$bindir/psql" --no-psqlrc --quiet -v ON_ERROR_STOP=1 \
    --host="$dir" --username="$superuser" --dbname=postgres >/dev/null <<EOF; then
CREATE ROLE $role LOGIN CREATEDB;
CREATE DATABASE $database OWNER $role;
EOF
    show_logs
    die "cannot create the database $database"
  fi
  echo "postgresql:///$database?host=$(url_encode "$dir")&user=$role"
}

stop() {
  [[ -e "$dir" ]] || return 0
  [[ -f "$dir/$marker" ]] || die "$dir is not a cluster made by $0: left alone"
  if [[ -f "$dir/data/postmaster.pid" ]]; then
    # As root, pg_ctl runs as the user that owns the data directory.
    [[ $(id -u) -eq 0 ]] && run_user=$(stat -c %U "$dir/data")
    as_server "$bindir/pg_ctl" --pgdata="$dir/data" --mode=immediate --wait --silent stop >/dev/null 2>&1 || true
  fi
  rm -rf -- "$dir"
}

case "$command" in
  start) start ;;
  stop) stop ;;
  *) usage ;;
esac
