#!/usr/bin/env bash
# Installs the web UI's pinned npm assets (web/node_modules) with `npm ci`, only
# when they are missing or older than package-lock.json. Safe to run repeatedly.
set -euo pipefail
cd "$(dirname "$0")"
stamp=node_modules/.swinglab-lock.sha256
want=$(sha256sum package-lock.json | cut -d' ' -f1)
if [[ -f $stamp && "$(cat "$stamp")" == "$want" ]]; then
  exit 0
fi
npm ci --no-audit --no-fund --loglevel=error
echo "$want" >"$stamp"
