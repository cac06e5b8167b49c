#!/usr/bin/env bash
# Installs the Debian 12 packages swinglab needs to build, run and test.
# Idempotent: only missing packages are installed. Pass --test for the test tools.
set -euo pipefail

packages=(cmake g++ make pkg-config
  libboost-dev libsqlite3-dev libeigen3-dev nlohmann-json3-dev
  libcli11-dev libfast-float-dev libssl-dev
  libgtest-dev libgmock-dev libbenchmark-dev sqlite3)
if [[ "${1:-}" == "--test" ]]; then
  packages+=(chromium curl)
  command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  sudo_cmd=()
  [[ $(id -u) -ne 0 ]] && sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
