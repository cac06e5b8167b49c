#!/usr/bin/env bash
# Browser tests of the web UI: installs the pinned npm packages, then runs
# run.mjs, which starts BUILD_DIR/cli/swinglab serve on a free port with a
# temporary database and drives headless Debian Chromium against it.
# Usage: test/web/run.sh BUILD_DIR   (screenshots go to BUILD_DIR/screenshots/)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
build_dir=$(cd "${1:?usage: test/web/run.sh BUILD_DIR}" && pwd)

"$repo/web/install.sh"
cd "$here"
stamp=node_modules/.swinglab-lock.sha256
want=$(sha256sum package-lock.json | cut -d' ' -f1)
if [[ ! -f $stamp || "$(cat "$stamp")" != "$want" ]]; then
  npm ci --no-audit --no-fund --loglevel=error
  echo "$want" >"$stamp"
fi
exec node "$here/run.mjs" --build-dir "$build_dir" --repo "$repo"
