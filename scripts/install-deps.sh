#!/usr/bin/env bash
# Installs covplan's build and test dependencies on Debian bookworm. Idempotent: packages that are
# already installed are left as they are, and apt is only updated when something is missing.
# Usage: sudo bash scripts/install-deps.sh [--build-only] [--print]
#   --build-only  what scripts/build.sh needs, and no more (the container's build stage): no
#                 database or Redis servers, browser, npm, clang or Python, which only the tests run
#   --print       print the package list and install nothing
set -euo pipefail

build_only=false
print=false
for arg in "$@"; do
  case "$arg" in
    --build-only) build_only=true ;;
    --print) print=true ;;
    *) echo "install-deps: unknown argument '$arg' (--build-only, --print)" >&2; exit 2 ;;
  esac
done

# What scripts/build.sh compiles and links against (the tests' sources included).
packages=(
  build-essential cmake ninja-build pkg-config git
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libeigen3-dev libcgal-dev libgmp-dev libmpfr-dev libsuitesparse-dev libopenblas0-pthread libspdlog-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libpq-dev libhiredis-dev
  nlohmann-json3-dev libcli11-dev libsqlite3-dev libcpp-httplib-dev libssl-dev librsvg2-dev
  libproj-dev proj-data libboost-dev
)
# The build registers the browser test with the path of node (Debian's when the machine has none).
if ! command -v node > /dev/null; then packages+=(nodejs); fi

# What the tests run beside the build: the servers they start, the sanitizer compiler, the
# formatter and the linter .ci/run checks the sources with, the Python gRPC client of the examples test, the
# browser of the web view's tests and npm (Debian's when the machine has none of its own).
if ! $build_only; then
  packages+=(postgresql redis-server clang clang-format clang-tidy python3-grpcio python3-protobuf chromium fonts-dejavu-core)
  if ! command -v npm > /dev/null; then packages+=(npm); fi
fi

if $print; then
  printf '%s\n' "${packages[@]}"
  exit 0
fi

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
