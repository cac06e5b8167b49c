#!/usr/bin/env bash
# Fleet benchmark: import and batch reprocess throughput over HTTP, SQLite
# beside PostgreSQL, one server beside two on the same archive, in one run.
#
# Writes LOGS simulated 3,600-sample logs once (the seven presets in turn, one
# seed each), then for each configuration starts a fresh archive and its
# server(s) on loopback ports, uploads every log (POST /api/v1/logs) from
# CLIENTS concurrent connections spread over the servers, waits until no job is
# queued or running (every upload's analyze job done), then POSTs
# /api/v1/reprocess {"parameters": {"baseline_zero_deg": 1.0}} and waits until
# that job has succeeded. Prints one table at the end.
#
# Usage: bench/fleet/run.sh [--fsync] [BUILD_DIR] [LOGS] [CLIENTS]
#   BUILD_DIR  default build; LOGS default 1000; CLIENTS default 4
#   --fsync    run PostgreSQL with fsync, full_page_writes and synchronous_commit
#              on (scripts/pg-cluster.sh turns them off: a throw-away cluster)
# Needs curl, jq and PostgreSQL 15's server binaries (scripts/pg-cluster.sh).
set -euo pipefail

fsync=off
args=()
for arg in "$@"; do
  case "$arg" in
    --fsync) fsync=on ;;
    -h | --help) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) args+=("$arg") ;;
  esac
done
build_dir=${args[0]:-build}
logs=${args[1]:-1000}
clients=${args[2]:-4}
root=$(cd "$(dirname "$0")/../.." && pwd)
swinglab="$build_dir/cli/swinglab"
[[ -x "$swinglab" ]] || { echo "no $swinglab (cmake --build $build_dir --target swinglab)" >&2; exit 1; }
psql_bin=${PG_BINDIR:-/usr/lib/postgresql/15/bin}/psql

load_start=$(cut -d' ' -f1-3 /proc/loadavg)
work=$(mktemp -d)
pg_dir=""
server_pids=()
# CPU seconds of the servers stopped last (user + system, all threads).
server_cpu=0
# cpu_ticks PID [CHILDREN]: its user + system clock ticks, with those of its
# waited-for children when CHILDREN is 1 (fields 14-17 of /proc/PID/stat).
cpu_ticks() {
  sed 's/.*) //' "/proc/$1/stat" | awk -v c="${2:-0}" '{ print $12 + $13 + c * ($14 + $15) }'
}
tck=$(getconf CLK_TCK)
stop_servers() {
  local pid ticks=0
  for pid in "${server_pids[@]}"; do ticks=$((ticks + $(cpu_ticks "$pid" 2>/dev/null || echo 0))); done
  server_cpu=$(awk -v t="$ticks" -v h="$tck" 'BEGIN { printf "%.1f", t / h }')
  for pid in "${server_pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${server_pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  server_pids=()
}
cleanup() {
  stop_servers
  if [[ -n "$pg_dir" ]]; then "$root/scripts/pg-cluster.sh" stop "$pg_dir" || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

now() { date +%s.%N; }
# rate COUNT START END: COUNT per second between two times from now().
rate() { awk -v n="$1" -v a="$2" -v b="$3" 'BEGIN { printf "%.1f", n / (b - a) }'; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }

# The logs, written once and uploaded by every configuration.
presets=(original hard1 hard2 soft1 soft2 combined dipole)
mkdir -p "$work/logs"
echo "writing $logs logs of 3,600 samples ..." >&2
# shellcheck disable=SC2016 # $0 and $@ are the inner shell's
for ((i = 0; i < logs; i++)); do
  printf '%s --seed %d -o %s/logs/%05d.csv\n' "${presets[i % ${#presets[@]}]}" $((1000 + i)) "$work" "$i"
done | xargs -P 2 -L 1 sh -c 'exec "$0" simulate --case "$@"' "$swinglab"
log_bytes=$(du -sb "$work/logs" | cut -f1)

# start_server DB NAME: a server on a free loopback port; sets base to its URL.
# (Not in a command substitution: the server's pid must reach server_pids.)
base=""
start_server() {
  local db=$1 name=$2
  "$swinglab" serve --address 127.0.0.1 --port 0 --db "$db" > "$work/$name.out" 2> "$work/$name.err" &
  server_pids+=($!)
  for _ in $(seq 300); do grep -q "listening on" "$work/$name.out" 2>/dev/null && break; sleep 0.1; done
  base=$(grep -o 'http://[^ ]*' "$work/$name.out" | head -1) ||
    { echo "$name did not start:" >&2; cat "$work/$name.err" >&2; exit 1; }
}

# jobs_total BASE STATE: how many jobs are in that state.
jobs_total() { curl -sf "$1/api/v1/jobs?state=$2&limit=1" | jq -r .total; }

# One throw-away cluster, a fresh database in it for each PostgreSQL configuration.
pg_url=""
pg_start() {
  pg_dir=$(mktemp -d)
  rmdir "$pg_dir"
  pg_url=$("$root/scripts/pg-cluster.sh" start "$pg_dir")
  if [[ $fsync == on ]]; then
    pg_admin -c "ALTER SYSTEM SET fsync = on" -c "ALTER SYSTEM SET full_page_writes = on" \
      -c "ALTER SYSTEM SET synchronous_commit = on" -c "SELECT pg_reload_conf()" > /dev/null
  fi
  echo "PostgreSQL: $(pg_admin -At -c "SELECT version()" | cut -d' ' -f1-2)," \
    "fsync $(pg_admin -At -c "SHOW fsync"), synchronous_commit $(pg_admin -At -c "SHOW synchronous_commit")" >&2
}
pg_admin() {
  "$psql_bin" --no-psqlrc --quiet -v ON_ERROR_STOP=1 --host="$pg_dir" --username=postgres --dbname=postgres "$@"
}
# pg_database NAME: creates it and prints its URL.
pg_database() {
  pg_admin -c "CREATE DATABASE $1 OWNER swinglab" > /dev/null
  echo "postgresql:///$1?${pg_url#*\?}"
}

results="$work/results"
# run_config NAME SERVERS KIND: one configuration, one line of $results.
run_config() {
  local name=$1 servers=$2 kind=$3 db bases=() k
  if [[ $kind == sqlite ]]; then
    mkdir -p "$work/$name"
    db="$work/$name/archive.db"
  else
    db=$(pg_database "fleet_${name//-/_}")
  fi
  for ((k = 1; k <= servers; k++)); do
    start_server "$db" "$name-$k"
    bases+=("$base")
  done
  echo "== $name: ${bases[*]}" >&2

  # One curl with CLIENTS parallel transfers on kept-alive connections; the
  # uploads alternate between the servers.
  local config="$work/$name.curl" i
  echo "parallel" > "$config"
  echo "parallel-max = $clients" >> "$config"
  for ((i = 0; i < logs; i++)); do
    ((i > 0)) && echo "next" >> "$config"
    printf 'url = "%s/api/v1/logs"\nrequest = "POST"\nheader = "Content-Type: text/csv"\n' \
      "${bases[i % servers]}" >> "$config"
    printf 'data-binary = "@%s/logs/%05d.csv"\noutput = "/dev/null"\nwrite-out = "%%{http_code}\\n"\nsilent\n' \
      "$work" "$i" >> "$config"
  done

  local t0 t_up t_done t_re pg_ticks=0
  [[ $kind == postgresql ]] && pg_ticks=$(cpu_ticks "$(head -1 "$pg_dir/data/postmaster.pid")" 1)
  t0=$(now)
  curl --config "$config" > "$work/$name.codes" 2> "$work/$name.curl.err" || true
  t_up=$(now)
  local created
  created=$(grep -c '^201$' "$work/$name.codes" || true)
  while (($(jobs_total "${bases[0]}" queued) + $(jobs_total "${bases[0]}" running) > 0)); do sleep 0.2; done
  t_done=$(now)
  local failed
  failed=$(jobs_total "${bases[0]}" failed)

  local job
  job=$(curl -sf -X POST -H 'Content-Type: application/json' \
    --data '{"parameters": {"baseline_zero_deg": 1.0}}' "${bases[0]}/api/v1/reprocess" | jq -r .job.id)
  t_re=$(now)
  local state="" doc
  while :; do
    doc=$(curl -sf "${bases[0]}/api/v1/jobs/$job")
    state=$(jq -r .state <<< "$doc")
    [[ $state == succeeded || $state == failed ]] && break
    sleep 0.2
  done
  local t_end re_done re_failed
  t_end=$(now)
  re_done=$(jq -r .progress.done <<< "$doc")
  re_failed=$(jq -r .progress.failed <<< "$doc")
  stop_servers
  # PostgreSQL's CPU: the postmaster and its exited children, the backends
  # that served these servers (its background processes still running are
  # not counted).
  local pg_cpu=-
  if [[ $kind == postgresql ]]; then
    sleep 0.5
    pg_cpu=$(awk -v a="$pg_ticks" -v b="$(cpu_ticks "$(head -1 "$pg_dir/data/postmaster.pid")" 1)" -v h="$tck" \
      'BEGIN { printf "%.1f", (b - a) / h }')
  fi

  printf '%s|%s|%s|%s|%s|%s|%s|%s|%s|%s\n' "$name" "$created of $logs" \
    "$(rate "$created" "$t0" "$t_up") ($(secs "$t0" "$t_up") s)" \
    "$(rate "$created" "$t0" "$t_done") ($(secs "$t0" "$t_done") s)" "$(secs "$t_up" "$t_done") s" \
    "$(rate "$re_done" "$t_re" "$t_end") ($(secs "$t_re" "$t_end") s)" "$state, $re_done done" \
    "$failed / $re_failed" "$server_cpu" "$pg_cpu" >> "$results"
  tail -1 "$results" >&2
}

run_config sqlite-1 1 sqlite
run_config sqlite-2 2 sqlite
pg_start
run_config postgresql-1 1 postgresql
run_config postgresql-2 2 postgresql

echo
echo "$logs logs of 3,600 samples ($((log_bytes / 1000000)) MB), $clients concurrent uploads," \
  "PostgreSQL fsync $fsync, $(nproc) cores; load average at the start $load_start, at the end $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| configuration | uploads 201 | uploads/s | analysed logs/s, from the first upload | all analysed, after the last upload | reprocess logs/s | reprocess job | failed jobs (analyze / reprocess logs) | CPU s swinglab | CPU s postgres |"
echo "|---|---:|---:|---:|---:|---:|---|---:|---:|---:|"
awk -F'|' '{ line = "|"; for (i = 1; i <= NF; i++) line = line " " $i " |"; print line }' "$results"
