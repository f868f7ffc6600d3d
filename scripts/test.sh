#!/usr/bin/env bash
# The README's test command: installs dependencies, builds, runs every test (ctest): the GoogleTest
# suites and the web view's browser test.
# Usage: bash scripts/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/install-browser-deps.sh
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j "$(nproc)"
