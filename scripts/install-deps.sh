#!/usr/bin/env bash
# Installs the Debian 12 packages swinglab needs to build, run and test.
# Idempotent: only missing packages are installed. Flags, combinable:
#   --test  the test tools (Chromium, curl, Node.js), the PostgreSQL 15
#           server that scripts/pg-cluster.sh runs a throw-away cluster of
#           (Debian may also create and start its own main cluster on install:
#           harmless, the tests never use it), and nginx for test/deploy
#           (Debian may start its own nginx on port 80 on install: harmless
#           too, the test runs another on a free loopback port)
#   --fuzz  clang 16 with libc++ and its sanitizer/libFuzzer runtimes (scripts/fuzz.sh)
#   --bench the peers the benchmarks compare against, never needed by CI:
#           numpy, pandas, scikit-image and OpenCV for bench/peers, wrk and nginx for bench/http
set -euo pipefail

packages=(cmake g++ make pkg-config
  libboost-dev libsqlite3-dev libeigen3-dev nlohmann-json3-dev
  libcli11-dev libfast-float-dev libssl-dev zlib1g-dev libpq-dev
  libgtest-dev libgmock-dev libbenchmark-dev sqlite3)
for flag in "$@"; do
  case "$flag" in
    --test)
      packages+=(chromium curl python3 postgresql nginx)
      command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)
      ;;
    --fuzz)
      # Debian's clang-14 cannot compile std::expected against libstdc++ 12;
      # clang-16 with libc++ 16 can. llvm-16 brings the llvm-symbolizer that
      # turns sanitizer reports into function names and lines.
      packages+=(clang-16 libc++-16-dev libc++abi-16-dev libclang-rt-16-dev llvm-16)
      ;;
    --bench)
      packages+=(python3-numpy python3-pandas python3-skimage python3-opencv wrk nginx)
      ;;
    *)
      echo "usage: $0 [--test] [--fuzz] [--bench]" >&2
      exit 2
      ;;
  esac
done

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
