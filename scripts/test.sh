#!/usr/bin/env bash
# Installs what is missing, builds with warnings as errors, and runs every test:
# the GoogleTest suites through ctest, the nginx deployment (test/deploy), the
# browser tests of the web UI, the same suites again under ASan+UBSan
# (scripts/sanitize.sh), and every fuzz harness for 30 s (scripts/fuzz.sh).
# Locally, SWINGLAB_SKIP_SANITIZE=1 and SWINGLAB_SKIP_FUZZ=1 leave out the last
# two; .ci/run never does.
# Before the tests, a throw-away PostgreSQL cluster is started in a temporary
# directory (scripts/pg-cluster.sh) for the PostgreSQL storage tests, of ctest
# and of the sanitizer stage alike; it is stopped and removed when this script
# ends, however it ends.
set -euo pipefail
cd "$(dirname "$0")/.."

# Runs one stage and prints how long it took (fuzz/README.md keeps the figures).
stage() {
  local name=$1 start=$SECONDS
  shift
  "$@"
  echo "stage $name: $((SECONDS - start)) s"
}

# Seconds each fuzz harness runs in CI: the floor that issue 9 sets.
fuzz_seconds=30

build_dir=${BUILD_DIR:-build}
stage install-deps scripts/install-deps.sh --test
stage build env BUILD_DIR="$build_dir" scripts/build.sh -DSWINGLAB_WERROR=ON

# The PostgreSQL storage tests connect to SWINGLAB_TEST_POSTGRES_URL and, with
# SWINGLAB_REQUIRE_POSTGRES=1, fail rather than skip without it. The stages
# below, scripts/sanitize.sh too, inherit both.
pg_dir=$(mktemp -d "${TMPDIR:-/tmp}/swinglab-pg.XXXXXX")
stop_pg() { scripts/pg-cluster.sh stop "$pg_dir" || true; }
trap stop_pg EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP
start=$SECONDS
SWINGLAB_TEST_POSTGRES_URL=$(scripts/pg-cluster.sh start "$pg_dir")
export SWINGLAB_TEST_POSTGRES_URL SWINGLAB_REQUIRE_POSTGRES=1
echo "stage pg-cluster: $((SECONDS - start)) s ($SWINGLAB_TEST_POSTGRES_URL)"

stage ctest ctest --test-dir "$build_dir" --output-on-failure -j2 --timeout 600
# deploy/nginx.conf in front of two servers on one archive: the PostgreSQL
# cluster above, through SWINGLAB_TEST_POSTGRES_URL.
stage deploy test/deploy/run.sh "$build_dir"
if [[ -f test/web/package.json ]]; then
  [[ -x web/install.sh ]] && stage web-install web/install.sh
  stage web-tests test/web/run.sh "$build_dir"
fi
if [[ "${SWINGLAB_SKIP_SANITIZE:-}" == 1 ]]; then
  echo "stage sanitize: skipped (SWINGLAB_SKIP_SANITIZE=1)"
else
  stage sanitize scripts/sanitize.sh
fi
if [[ "${SWINGLAB_SKIP_FUZZ:-}" == 1 ]]; then
  echo "stage fuzz: skipped (SWINGLAB_SKIP_FUZZ=1)"
else
  stage fuzz scripts/fuzz.sh "$fuzz_seconds"
fi
