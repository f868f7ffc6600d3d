#!/usr/bin/env bash
# The README's test command: installs dependencies, builds, runs every GoogleTest suite (ctest).
# Usage: bash scripts/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j "$(nproc)"
