#!/usr/bin/env bash
# The C++ sources in .clang-format's style (Google, 120 columns). .ci/run checks them.
# Usage: bash scripts/format.sh           formats every tracked .cc and .h file in place
#        bash scripts/format.sh --check   lists the files that differ and fails if any does
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.cc' '*.h' ':!:tests/browser/*')
if [[ ${1:-} == --check ]]; then
  bad=()
  for f in "${files[@]}"; do
    clang-format --dry-run --Werror "$f" > /dev/null 2>&1 || bad+=("$f")
  done
  if ((${#bad[@]} > 0)); then
    printf 'format: not in .clang-format style: %s\n' "${bad[@]}" >&2
    echo "format: run bash scripts/format.sh and commit the result" >&2
    exit 1
  fi
  echo "format: ${#files[@]} files in .clang-format style"
else
  clang-format -i "${files[@]}"
fi
