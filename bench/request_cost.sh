#!/usr/bin/env bash
# The request-cost reproducers of issue 27 against the covplan-server binary: for each, the answer,
# the seconds it took and the server's RSS before and after (MiB, /proc/PID/status), as README's
# Security section tabulates them.
#   bash bench/request_cost.sh [build=build]
set -euo pipefail
build=${1:-build}
server="$PWD/$build/server/covplan-server"
work=$(mktemp -d /tmp/covplan-cost-XXXXXX)
pids=()
cleanup() { kill "${pids[@]}" 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT

rss() { awk '/VmRSS/ {printf "%.0f", $2 / 1024}' "/proc/$1/status"; }
start() {  # name, extra flags...: starts a server on a free port; sets port and pid
  local name=$1
  shift
  port=$((30000 + RANDOM % 20000))
  "$server" --grpc-port 0 --http-port "$port" --data-dir "$work/$name" --default-vertices 3000 --log-level warn \
    "$@" > "$work/$name.log" 2>&1 &
  pid=$!
  pids+=("$pid")
  for _ in $(seq 300); do curl -sf "http://127.0.0.1:$port/healthz" > /dev/null && return; sleep 0.1; done
  echo "server $name did not start" >&2
  exit 1
}
row() {  # what, answer, seconds, rss before, rss after
  printf '| %s | %s | %s | %s | %s |\n' "$1" "$2" "$3" "$4" "$5"
}
now() { date +%s.%N; }
since() { python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.2f}')" "$1" "$(now)"; }

echo "| reproducer | answer | s | RSS before MiB | RSS after MiB |"
echo "|---|---|---|---|---|"

start plain
base="http://127.0.0.1:$port"
region=$(curl -sf -X POST "$base/v1/regions" -H "Content-Type: application/json" --data-binary @examples/yard.geojson |
  python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
session=$(curl -sf -X POST "$base/v1/sessions" -H 'Content-Type: application/json' \
  -d '{"regionId": "'"$region"'", "agents": [{"id": "a"}, {"id": "b"}, {"id": "c"}]}' |
  python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
python3 - "$work" <<'PY'
import json, sys
for n in (300000, 900000):
    with open(f"{sys.argv[1]}/reports{n}.json", "w") as f:
        json.dump({"reports": [{"agentId": "x"}] * n}, f)
PY
for n in 300000 900000; do
  before=$(rss "$pid")
  t=$(now)
  answer=$(curl -s -o "$work/answer" -w '%{http_code}' -X POST "$base/v1/sessions/$session/reports" \
    -H 'Content-Type: application/json' --data-binary @"$work/reports$n.json" || true)
  seconds=$(since "$t")
  row "\`POST .../reports\` of $n reports ($(( $(stat -c %s "$work/reports$n.json") / 1048576 )) MiB)" \
    "$answer, $(head -c 120 "$work/answer" | tr -d '\n' | sed 's/|/\\|/g')" "$seconds" "$before" "$(rss "$pid")"
done

before=$(rss "$pid")
t=$(now)
curls=()
for i in $(seq 8); do
  curl -s -o /dev/null -X POST "$base/v1/sessions/$session/reports" -H 'Content-Type: application/json' \
    --data-binary @"$work/reports900000.json" &
  curls+=($!)
done
wait "${curls[@]}" || true
row "8 of those at once (900,000 each)" "413 each" "$(since "$t")" "$before" "$(rss "$pid")"

printf 'acme reader sha256:%s\n' "$(printf %s reader-key | sha256sum | cut -d' ' -f1)" > "$work/keys"
start keyed --api-keys "$work/keys"
head -c $((15 << 20)) /dev/zero | tr '\0' x > "$work/body15"
before=$(rss "$pid")
t=$(now)
curls=()
for i in $(seq 48); do
  curl -s -o /dev/null -w '%{http_code}\n' -X POST "http://127.0.0.1:$port/v1/regions" \
    -H 'Content-Type: application/json' --data-binary @"$work/body15" >> "$work/codes" 2>/dev/null &
  curls+=($!)
done
wait "${curls[@]}" || true
row "48 uploads of 15 MiB without a key, at once" "$(sort "$work/codes" | uniq -c | awk '{printf "%s x %s ", $1, $2}')" \
  "$(since "$t")" "$before" "$(rss "$pid")"
