#!/usr/bin/env bash
# Take-over of many sessions: three covplan-server replicas on one PostgreSQL (started here in a
# temporary directory, as user postgres when run as root), N sessions of 3 agents at 20 Hz created
# through replica 1, then kill -9 of replica 1; prints how long until each session answers 200 on
# a surviving replica (the median and the last). Each replica may run all N (--max-sessions; the
# default is 64).
#   bash bench/takeover_bench.sh [sessions=60] [build=build]
set -euo pipefail
n=${1:-60}
build=${2:-build}
server="$PWD/$build/server/covplan-server"
pgbin=$(ls -d /usr/lib/postgresql/*/bin | sort -V | tail -1)
work=$(mktemp -d /tmp/covplan-takeover-XXXXXX)
chmod 777 "$work"
as_pg() { if [[ $(id -u) -eq 0 ]]; then runuser -u postgres -- "$@"; else "$@"; fi; }
pgport=$((20000 + RANDOM % 20000))
as_pg "$pgbin/initdb" -D "$work/pg" -A trust -U covplan --no-sync > "$work/initdb.log"
as_pg "$pgbin/postgres" -D "$work/pg" -p "$pgport" -k "$work" -c listen_addresses=127.0.0.1 -c fsync=off \
  -c max_connections=200 > "$work/pg.log" 2>&1 &
pgpid=$!
pids=()
cleanup() { kill -9 "${pids[@]}" 2>/dev/null || true; kill "$pgpid" 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT
for _ in $(seq 100); do "$pgbin/pg_isready" -h 127.0.0.1 -p "$pgport" -q && break; sleep 0.1; done
url="postgresql://covplan@127.0.0.1:$pgport/postgres"
ports=()
for i in 0 1 2; do
  hp=$((pgport + 1 + i))
  "$server" --store "$url" --grpc-port 0 --http-port "$hp" --data-dir "$work/d$i" --default-vertices 1500 \
    --session-save-seconds 0.2 --max-sessions "$((n + 8))" --log-level warn > "$work/r$i.log" 2>&1 &
  pids+=($!)
  ports+=("$hp")
done
for p in "${ports[@]}"; do
  for _ in $(seq 300); do curl -sf "http://127.0.0.1:$p/readyz" > /dev/null && break; sleep 0.1; done
done
region=$(curl -sf -X POST "http://127.0.0.1:${ports[1]}/v1/regions" -H "Content-Type: application/json" --data-binary @examples/yard.geojson |
  python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
ids=()
for s in $(seq "$n"); do
  ids+=("$(curl -sf -X POST "http://127.0.0.1:${ports[1]}/v1/sessions" -H "Content-Type: application/json" \
    -d "{\"regionId\":\"$region\",\"agents\":[{\"id\":\"a\"},{\"id\":\"b\"},{\"id\":\"c\"}],\"rateHz\":20}" |
    python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')")
done
sleep 1
killed=$(date +%s.%N)
kill -9 "${pids[1]}"
python3 - "$killed" "${ports[0]}" "${ports[2]}" "${ids[@]}" <<'PY'
import sys, time, urllib.request, statistics
killed = float(sys.argv[1]); ports = sys.argv[2:4]; ids = sys.argv[4:]
back = {}
while len(back) < len(ids) and time.time() - killed < 30:
    for i in ids:
        if i in back: continue
        for p in ports:
            try:
                if urllib.request.urlopen(f"http://127.0.0.1:{p}/v1/sessions/{i}", timeout=1).status == 200:
                    back[i] = time.time() - killed
                    break
            except Exception:
                pass
    time.sleep(0.02)
t = sorted(back.values())
print(f"{len(ids)} sessions, {len(t)} back: median {statistics.median(t):.2f} s, last {t[-1]:.2f} s")
PY
