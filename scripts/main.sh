#!/usr/bin/env bash
# The README's main job at this stage: installs dependencies, builds, and maps the example region
# (examples/yard.geojson) onto its annulus, printing the summary and writing the mesh, the annulus
# image and the binary map under out/, then plans the case study (examples/case_study*) for 4 agents
# and writes out/plan.json. Usage: bash scripts/main.sh [REGION] [covplan map options]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
region="${1:-examples/yard.geojson}"
shift || true
mkdir -p out
./build/client/covplan map "$region" --export-mesh out/mesh.off --export-map out/annulus.off \
  --save-map out/map.cvpmap "$@"
echo "wrote out/mesh.off (mesh), out/annulus.off (its annulus image), out/map.cvpmap (binary map)"
./build/client/covplan plan examples/case_study.geojson --agents 4 --density examples/case_study_density.json \
  --start examples/case_study_start.json
./build/client/covplan plan examples/case_study.geojson --agents 4 --density examples/case_study_density.json \
  --start examples/case_study_start.json --json > out/plan.json
echo "wrote out/plan.json (the case study's plan for 4 agents)"
