#!/usr/bin/env bash
# Crash test at scale: 4 rounds of 150 distinct concurrent uploads to a real
# server on loopback, SIGKILL mid-way through each round, restart, and check
# that every acknowledged upload is present byte-identical and every job ends.
# Usage: bench/crash/run.sh BUILD_DIR [ROUNDS] [PER_ROUND]
# Exits non-zero on any lost upload or unfinished job.
set -euo pipefail
build_dir=${1:-build}
rounds=${2:-4}
per_round=${3:-150}
swinglab="$build_dir/cli/swinglab"
if [[ ! -x "$swinglab" ]]; then
  echo "no swinglab executable in $build_dir/cli (build the swinglab target first)" >&2
  exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Distinct small logs: one seed each, the presets in turn.
mkdir "$work/logs"
cases=(original hard1 hard2 soft1 soft2 combined)
count=$((rounds * per_round))
for ((i = 0; i < count; i++)); do
  "$swinglab" simulate --case "${cases[i % ${#cases[@]}]}" --seed "$((1000 + i))" --samples 360 \
    -o "$(printf '%s/logs/log-%04d.csv' "$work" "$i")"
done

python3 "$here/crash_test.py" --exe "$swinglab" --work "$work" --logs "$work/logs" \
  --rounds "$rounds" --per-round "$per_round"
