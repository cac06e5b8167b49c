#!/usr/bin/env bash
# Builds the libFuzzer harnesses of fuzz/ (clang++-16, libc++, ASan+UBSan) into
# build-fuzz/ (override with FUZZ_BUILD_DIR) and runs each for SECONDS (default
# 30) on a writable copy of its seed corpus. Exits non-zero on any finding and
# prints the path of the input that caused it. FUZZ_HARNESSES="json http"
# runs only those. See fuzz/README.md.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-30}
if ! [[ "$seconds" =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: $0 [SECONDS]  (a positive whole number, default 30)" >&2
  exit 2
fi
# Memory of one harness process: the HTTP harness with its in-memory archive
# stays far below this; a parser that amplifies its input does not.
rss_limit_mb=${FUZZ_RSS_LIMIT_MB:-2048}
# One input that takes longer than this is a finding (a hang or a quadratic path).
timeout_s=${FUZZ_TIMEOUT:-10}
# The seeds are below 64 KiB; inputs may grow to that size, enough for deep
# nesting and long lines without slowing every execution.
max_len=${FUZZ_MAX_LEN:-65536}
read -r -a harnesses <<<"${FUZZ_HARNESSES:-delimited json nmea parse ulog dataflash multipart http}"

scripts/install-deps.sh --fuzz
build_dir=${FUZZ_BUILD_DIR:-build-fuzz}
cmake -S . -B "$build_dir" -DCMAKE_CXX_COMPILER=clang++-16 -DCMAKE_BUILD_TYPE=Fuzz \
  -DSWINGLAB_FUZZ=ON -DSWINGLAB_BUILD_TESTS=OFF -DSWINGLAB_BUILD_BENCH=OFF >/dev/null
cmake --build "$build_dir" -j2 --target fuzzers

# The tracked seeds are never written to: each harness grows its own working
# corpus in the build folder (kept between runs), and its findings go to a
# folder that is emptied at every run.
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
# Reports name functions and lines only with the symbolizer of the same LLVM.
if [[ -z "${ASAN_SYMBOLIZER_PATH:-}" && -x /usr/lib/llvm-16/bin/llvm-symbolizer ]]; then
  export ASAN_SYMBOLIZER_PATH=/usr/lib/llvm-16/bin/llvm-symbolizer
fi
failed=()
for h in "${harnesses[@]}"; do
  binary="$build_dir/fuzz/fuzz_$h"
  if [[ ! -x "$binary" ]]; then
    echo "fuzz: no harness named '$h'" >&2
    exit 2
  fi
  corpus="$build_dir/fuzz-corpus/$h"
  findings="$build_dir/fuzz-findings/$h"
  log="$build_dir/fuzz-findings/$h.log"
  mkdir -p "$corpus"
  rm -rf "$findings"
  mkdir -p "$findings"
  cp -R fuzz/corpus/"$h"/. "$corpus"/
  chmod -R u+w "$corpus"
  args=(-max_total_time="$seconds" -rss_limit_mb="$rss_limit_mb" -timeout="$timeout_s" -max_len="$max_len"
    -artifact_prefix="$findings/" -print_final_stats=1)
  # The format-detecting harness takes the tokens of every format.
  dicts=("$h")
  [[ "$h" == parse ]] && dicts=(delimited json nmea ulog dataflash)
  dict="$build_dir/fuzz-findings/$h.dict"
  : >"$dict"
  for d in "${dicts[@]}"; do
    [[ -f "fuzz/dict/$d.dict" ]] && cat "fuzz/dict/$d.dict" >>"$dict"
  done
  [[ -s "$dict" ]] && args+=(-dict="$dict")

  start=$SECONDS
  status=0
  "$binary" "${args[@]}" "$corpus" >"$log" 2>&1 || status=$?
  shopt -s nullglob
  found=("$findings"/crash-* "$findings"/leak-* "$findings"/timeout-* "$findings"/oom-*)
  shopt -u nullglob
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  if ((status != 0 || ${#found[@]} > 0)); then
    failed+=("$h")
    echo "fuzz $h: FINDING after $((SECONDS - start)) s (exit $status); log: $log"
    grep -E '^(==[0-9]+==ERROR|SUMMARY|swinglab fuzz invariant)|runtime error|terminating due to' "$log" | head -5 || true
    for f in "${found[@]}"; do echo "  crashing input: $f"; done
    ((${#found[@]} > 0)) || tail -n 20 "$log"
  else
    echo "fuzz $h: ok, $runs inputs in $((SECONDS - start)) s, corpus $(find "$corpus" -type f | wc -l) files"
  fi
done

if ((${#failed[@]})); then
  echo "fuzz: findings in ${failed[*]} (reproduce: $build_dir/fuzz/fuzz_<harness> <input>; see fuzz/README.md)" >&2
  exit 1
fi
echo "fuzz: no findings in ${#harnesses[@]} harnesses, ${seconds} s each"
