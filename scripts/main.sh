#!/usr/bin/env bash
# The README's main job: installs dependencies, builds, and runs covplan-server on localhost with
# its embedded store in ./covplan-data and the example region (examples/yard.geojson) uploaded and
# mapped. It prints where to connect (gRPC and REST) and runs until SIGTERM or Ctrl-C, which
# drain it. Extra arguments go to the server (see `covplan-server --help`), for example
#   bash scripts/main.sh --grpc-port 50051 --http-port 8080 --data-dir /var/lib/covplan
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
exec ./build/server/covplan-server --host 127.0.0.1 --data-dir covplan-data --load-region examples/yard.geojson "$@"
