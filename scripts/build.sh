#!/usr/bin/env bash
# Configures and builds covplan (Release, Ninja, warnings as errors) into build/. Usage: bash scripts/build.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCOVPLAN_WERROR=ON
cmake --build build -j "$(nproc)"
