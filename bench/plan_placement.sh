#!/usr/bin/env bash
# Plans of the case study (examples/case_study.geojson at 20k vertices with its density) for
# N = 4, 16, 64, 256 from the default depot with one covplan binary: the plan's seconds (median of
# 3 runs), the search's seconds, imbalance, cost_world, when it converged and the farthest agent's
# distance from its target, and how near two agents came on the way (steps closer than the
# separation). Extra arguments go to `covplan plan` (e.g. --placement annulus).
#   bash bench/plan_placement.sh build/client/covplan [--placement annulus]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$1
shift
out=$(mktemp)
trap 'rm -f "$out"' EXIT
echo "| N | plan s (median of 3) | search s | imbalance | cost_world m^2 | converged at t | farthest from target m | closest approach m (steps closer than the separation) |"
echo "|---|---|---|---|---|---|---|---|"
for n in 4 16 64 256; do
  seconds=()
  for _ in 1 2 3; do
    "$bin" plan examples/case_study.geojson --agents "$n" --density examples/case_study_density.json --json --quiet "$@" \
      > "$out" 2> /dev/null || true
    seconds+=("$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["seconds"])' "$out")")
  done
  python3 - "$out" "$n" "${seconds[@]}" << 'PY'
import json, sys
p = json.load(open(sys.argv[1]))
s = sorted(float(x) for x in sys.argv[3:])
print(f"| {sys.argv[2]} | {s[len(s) // 2]:.3f} | {p.get('searchSeconds', 0):.3f} | {p.get('imbalance', 0):.2g} | "
      f"{p['costWorld']:.4f} | {p.get('convergedAt', 'no')} | {p.get('maxTargetDistance', 'n/a')} | "
      f"{p.get('closestApproach', 0):.3f} ({p.get('closeApproaches', 0)}) |")
PY
done
