#!/usr/bin/env bash
# clang-tidy with .clang-tidy's checks over the layers between the wire and the core: the server,
# the client and the API conversions (every unit of theirs in the build's compile_commands.json,
# a unity group as one unit). .ci/run runs it after the tests; any finding fails it.
# Usage: bash scripts/tidy.sh [build dir]   (default: build, configured by scripts/build.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
jobs=$(nproc)
mapfile -t units < <(python3 - "$build/compile_commands.json" <<'PY'
import json, sys
for e in json.load(open(sys.argv[1])):
    f = e["file"]
    if "/tests/" in f or "/proto/" in f or "web_assets" in f or "/examples/" in f:
        continue
    if any(d in f for d in ("/server/", "/client/", "/api/src/")):
        print(f)
PY
)
start=$(date +%s)
# g++'s warning flags in the compile commands are unknown to clang; its own warnings are the
# build's business, not tidy's.
if printf '%s\0' "${units[@]}" | xargs -0 -n 1 -P "$jobs" clang-tidy -p "$build" --quiet --warnings-as-errors='*' \
     --extra-arg=-Wno-unknown-warning-option --extra-arg=-Wno-everything 2> "$build/tidy.log" > "$build/tidy.out"; then
  echo "tidy: ${#units[@]} units clean in $(( $(date +%s) - start )) s"
else
  grep -E "(warning|error):" "$build/tidy.out" "$build/tidy.log" | sort -u >&2 || cat "$build/tidy.log" >&2
  echo "tidy: findings above (clang-tidy -p $build <file>; .clang-tidy lists the checks)" >&2
  exit 1
fi
