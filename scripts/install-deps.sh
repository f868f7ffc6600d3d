#!/usr/bin/env bash
# Installs covplan's build and test dependencies on Debian bookworm. Idempotent: packages that are
# already installed are left as they are, and apt is only updated when something is missing.
# Usage: sudo bash scripts/install-deps.sh
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libeigen3-dev libcgal-dev libgmp-dev libmpfr-dev libsuitesparse-dev libopenblas0-pthread libspdlog-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  postgresql libpq-dev redis-server libhiredis-dev
  nlohmann-json3-dev libcli11-dev libsqlite3-dev libcpp-httplib-dev libssl-dev librsvg2-dev
  libproj-dev proj-data libboost-dev clang
  python3-grpcio python3-protobuf
  chromium fonts-dejavu-core
)

# The web view's browser tests run on Node and npm: Debian's when the machine has none of its own.
if ! command -v node > /dev/null || ! command -v npm > /dev/null; then packages+=(nodejs npm); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -q
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
