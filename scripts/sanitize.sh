#!/usr/bin/env bash
# The hardening run: the whole build with clang under AddressSanitizer and UndefinedBehaviorSanitizer
# (and libFuzzer's coverage), every GoogleTest suite under it, then each libFuzzer target for
# FUZZ_SECONDS (default 60) from its seed corpus in tests/fuzz/corpus. Any sanitizer report, test
# failure or fuzzer crash fails the run. Usage: bash scripts/sanitize.sh [build dir, default build-asan]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
seconds=${FUZZ_SECONDS:-60}
flags="-O1 -gline-tables-only -fno-omit-frame-pointer -fsanitize=address,undefined,fuzzer-no-link -fno-sanitize-recover=undefined"
CC=clang CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=None -DCOVPLAN_BUILD_BENCH=OFF -DCOVPLAN_FUZZ=ON \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined"
cmake --build "$build" -j "$(nproc)"

# Leaks are checked too; the suppressions name third-party singletons that live to the exit.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1"
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
start=$(date +%s)
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" --timeout 900
echo "sanitize: test suite clean under ASan+UBSan in $(( $(date +%s) - start )) s"

for target in geojson mesh_io density http_request drive_report; do
  corpus="$build/fuzz-corpus/$target"
  mkdir -p "$corpus"
  log="$build/fuzz-$target.log"
  if ! "$build/tests/fuzz/${target}_fuzz" -max_total_time="$seconds" -max_len=16384 -timeout=20 -rss_limit_mb=4096 \
      -print_final_stats=1 "$corpus" "tests/fuzz/corpus/$target" > "$log" 2>&1; then
    tail -n 60 "$log"
    echo "sanitize: fuzz target $target failed (reproducer: $build/crash-* or $PWD/crash-*)"
    exit 1
  fi
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  echo "sanitize: fuzz $target: $runs executions in $seconds s, no crash"
done
