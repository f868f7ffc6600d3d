#!/usr/bin/env bash
# Generates covplan's Python stubs with Debian's protoc and gRPC plugin (protobuf-compiler and
# protobuf-compiler-grpc; the runtime is python3-grpcio and python3-protobuf). Debian's
# python3-grpc-tools (1.14) predates proto3 `optional` and cannot compile covplan.proto.
# Usage: bash client/examples/python/gen_stubs.sh OUT_DIR   (then PYTHONPATH=OUT_DIR)
set -euo pipefail
out=${1:?usage: gen_stubs.sh OUT_DIR}
root=$(cd "$(dirname "$0")/../../.." && pwd)
mkdir -p "$out"
protoc -I "$root/proto" --python_out="$out" --grpc_python_out="$out" \
  --plugin=protoc-gen-grpc_python="$(command -v grpc_python_plugin)" "$root/proto/covplan/v1/covplan.proto"
# The health protocol as top-level health_pb2 / health_pb2_grpc (a grpc/ folder would shadow the
# grpc package itself).
protoc -I "$root/proto/grpc/health/v1" --python_out="$out" --grpc_python_out="$out" \
  --plugin=protoc-gen-grpc_python="$(command -v grpc_python_plugin)" "$root/proto/grpc/health/v1/health.proto"
touch "$out/covplan/__init__.py" "$out/covplan/v1/__init__.py"
