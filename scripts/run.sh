#!/usr/bin/env bash
# Quick start: installs what is missing, builds, and runs the swinglab server
# on ./swinglab.db at http://127.0.0.1:8080 (arguments go to `swinglab serve`).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh -DSWINGLAB_BUILD_BENCH=OFF
[[ -x web/install.sh ]] && web/install.sh
exec "${BUILD_DIR:-build}/cli/swinglab" serve "$@"
