#!/usr/bin/env bash
# Configures and builds covplan (Release, Ninja) into build/. Usage: bash scripts/build.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$(nproc)"
