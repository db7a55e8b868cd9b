#!/usr/bin/env bash
# Failover time of ferretd replicas: a throw-away PostgreSQL 15, three replicas on it behind
# docker/haproxy.cfg, ferret-loadbench robots through the proxy, and a replica killed with
# SIGKILL every --every seconds (each in turn, restarted with its id a few seconds later).
# Failover time of a session hit by a kill = its last answer before the kill -> its first
# answer after it (the step log's completion times in the store; the answer after includes
# that step's planning budget). Prints each kill's figures and p50 / max over all, and what
# the store wrote per answered step (transactions, WAL bytes; --kills 0 measures that alone).
#
#   scripts/bench-failover.sh [--kills 20] [--every 8] [--sessions 6] [--budget 0.05]
#                             [--lease 2] [--scene scenes/table_16.yaml]
# Needs a release build, postgresql-15 and haproxy (scripts/install-deps.sh). KEEP=1 keeps the
# logs and the store in the temporary directory it names.
set -euo pipefail
cd "$(dirname "$0")/.."
kills=20 every=8 sessions=6 budget=0.05 lease=2 scene=scenes/table_16.yaml
while [ $# -gt 0 ]; do
  case $1 in
    --kills) kills=$2; shift 2 ;;
    --every) every=$2; shift 2 ;;
    --sessions) sessions=$2; shift 2 ;;
    --budget) budget=$2; shift 2 ;;
    --lease) lease=$2; shift 2 ;;
    --scene) scene=$2; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
B=build/release
pgbin=/usr/lib/postgresql/15/bin
tmp=$(mktemp -d /tmp/ferret-failover-XXXXXX)
chmod 755 "$tmp"
as_pg=()
[ "$(id -u)" = 0 ] && { chown postgres "$tmp"; as_pg=(runuser -u postgres --); }
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  "${as_pg[@]}" "$pgbin/pg_ctl" -D "$tmp/pg" -m immediate stop >/dev/null 2>&1 || true
  if [ -n "${KEEP:-}" ]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

pgport=$(free_port)
"${as_pg[@]}" "$pgbin/initdb" -D "$tmp/pg" -A trust -U ferret >/dev/null
"${as_pg[@]}" "$pgbin/pg_ctl" -D "$tmp/pg" -w -l "$tmp/pg.log" \
  -o "-p $pgport -k $tmp -c listen_addresses=127.0.0.1" start >/dev/null
store="postgresql://ferret@127.0.0.1:$pgport/postgres"

declare -A replica_pid replica_port
start_replica() {  # start_replica I
  local i=$1
  rm -f "$tmp/port-$i"
  $B/server/ferretd --listen "127.0.0.1:${replica_port[$i]:-0}" --store "$store" \
    --replica-id "r$i" --lease-seconds "$lease" --port-file "$tmp/port-$i" \
    >> "$tmp/ferretd-$i.log" 2>&1 &
  replica_pid[$i]=$!
  pids+=($!)
  disown $!  # killed on purpose: no job notices
  for _ in $(seq 100); do [ -s "$tmp/port-$i" ] && break; sleep 0.1; done
  replica_port[$i]=$(cat "$tmp/port-$i")
}
for i in 1 2 3; do start_replica $i; done
proxy_port=$(free_port)
FERRET_PROXY_LISTEN=127.0.0.1:$proxy_port FERRET_REPLICA_1=127.0.0.1:${replica_port[1]} \
  FERRET_REPLICA_2=127.0.0.1:${replica_port[2]} FERRET_REPLICA_3=127.0.0.1:${replica_port[3]} \
  haproxy -db -f docker/haproxy.cfg > "$tmp/haproxy.log" 2>&1 &
pids+=($!)
disown $!
sleep 1

sql() { psql -h 127.0.0.1 -p "$pgport" -U ferret -d postgres -At -c "$1"; }
wal0=$(sql "SELECT pg_current_wal_lsn()")
xact0=$(sql "SELECT xact_commit FROM pg_stat_database WHERE datname = 'postgres'")
duration=$(( (kills + 1) * every + 5 ))
$B/client/ferret-loadbench --server 127.0.0.1:$proxy_port --scene "$scene" --sessions "$sessions" \
  --budget-seconds "$budget" --duration "$duration" --json > "$tmp/load.json" 2> "$tmp/load.log" &
load=$!
pids+=($load)
: > "$tmp/kills"
sleep "$every"
for k in $(seq 1 "$kills"); do
  i=$(( (k - 1) % 3 + 1 ))
  kill -9 "${replica_pid[$i]}"
  date +%s.%N >> "$tmp/kills"
  sleep 3
  start_replica "$i"
  sleep $(( every - 3 ))
done
# It exits non-zero when an episode ended in an error: reported below, not fatal.
wait "$load" || echo "ferret-loadbench: $(tail -3 "$tmp/load.log")"
xact1=$(sql "SELECT xact_commit FROM pg_stat_database WHERE datname = 'postgres'")
wal_bytes=$(sql "SELECT pg_current_wal_lsn() - '$wal0'::pg_lsn")
answered=$(sql "SELECT count(*) FROM steps")
psql -h 127.0.0.1 -p "$pgport" -U ferret -d postgres -At -F ' ' \
  -c "SELECT session_id, sequence, completed_at FROM steps ORDER BY session_id, sequence" \
  > "$tmp/steps"
echo "load: $(python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); print({k: j[k] for k in j if k in ("steps","errors","episodes","overhead_p50_ms","overhead_p99_ms","latency_p99_ms")})' "$tmp/load.json")"
echo "takeovers: $(cat "$tmp"/ferretd-*.log | grep -c 'taken over from replica' || true) ($(cat "$tmp"/ferretd-*.log | grep -c '(gone)' || true) from a replica gone)"
echo "store: $answered steps answered, $(( (xact1 - xact0) / (answered > 0 ? answered : 1) )) transactions and $(( wal_bytes / 1024 / (answered > 0 ? answered : 1) )) kB of WAL per step (over the whole run, reads included)"
python3 - "$tmp/kills" "$tmp/steps" <<'EOF'
import sys, statistics
kills = [float(l) for l in open(sys.argv[1]) if l.strip()]
steps = {}
for line in open(sys.argv[2]):
    sid, seq, t = line.split()
    steps.setdefault(sid, []).append(float(t))
gaps = []
for n, k in enumerate(kills, 1):
    hit = []
    for times in steps.values():
        before = [t for t in times if t <= k]
        after = [t for t in times if t > k]
        if before and after and after[0] - before[-1] > 0.5:
            hit.append(after[0] - before[-1])
    gaps += hit
    print(f"kill {n}: {len(hit)} sessions failed over, " +
          (f"{min(hit):.2f}-{max(hit):.2f} s" if hit else "none in flight"))
if gaps:
    print(f"failover over {len(gaps)} sessions: p50 {statistics.median(gaps):.2f} s, "
          f"max {max(gaps):.2f} s")
EOF
