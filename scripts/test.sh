#!/usr/bin/env bash
# Installs what is missing, builds with warnings as errors, and runs every test:
# the GoogleTest suites through ctest, then the browser tests of the web UI.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --test
BUILD_DIR=${BUILD_DIR:-build} scripts/build.sh -DSWINGLAB_WERROR=ON
ctest --test-dir "${BUILD_DIR:-build}" --output-on-failure -j2 --timeout 600
if [[ -f test/web/package.json ]]; then
  [[ -x web/install.sh ]] && web/install.sh
  test/web/run.sh "${BUILD_DIR:-build}"
fi
