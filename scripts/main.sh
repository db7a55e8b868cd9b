#!/usr/bin/env bash
# The main job from a fresh Debian 12 machine: installs what is missing, builds the release
# preset, starts ferretd on loopback with its SQLite store, and lets a simulated robot find the
# target of scenes/hidden_1.yaml (a cup behind a U of boxes) through it, step by step. Writes
# the final belief picture (belief.png), the episode's trace (trace.json, drawn as trace.png)
# and leaves the store for `ferret` to inspect.
#
# The robot is sensor-level: it streams rendered RGB-D frames (640x480 cloud and image, with
# depth noise and localization error) and ferretd's perception turns them into objects.
# `--mode measurement` skips the rendering and perception (what benchmarks use).
#
# Extra arguments go to ferret-sim, e.g. `--planner pomcp_f --budget-seconds 2`.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release
cmake --build --preset release --target ferretd ferret-sim ferret
bin=./build/release
out=${FERRET_MAIN_DIR:-./ferret-main}
mkdir -p "$out"
rm -f "$out/port"

"$bin/server/ferretd" --listen 127.0.0.1:0 --store "$out/ferret.db" --port-file "$out/port" \
  >"$out/ferretd.log" 2>&1 &
server=$!
trap 'kill -TERM $server 2>/dev/null; wait $server 2>/dev/null || true' EXIT
for _ in $(seq 100); do [[ -s "$out/port" ]] && break; sleep 0.1; done
if [[ ! -s "$out/port" ]]; then
  echo "ferretd did not start:" >&2
  cat "$out/ferretd.log" >&2
  exit 1
fi
export FERRET_SERVER="127.0.0.1:$(cat "$out/port")"
echo "== ferretd on $FERRET_SERVER, store $out/ferret.db"
"$bin/client/ferret" health

echo
echo "== a simulated robot searches scenes/hidden_1.yaml (sensor frames, GPOMCP, 1 s per step)"
"$bin/client/ferret-sim" --scene scenes/hidden_1.yaml --mode sensor --seed 1 \
  --budget-seconds 1 --belief-png "$out/belief.png" --trace "$out/trace.json" --keep-open "$@"
scripts/plot-trace.py "$out/trace.json" -o "$out/trace.png"

echo
echo "== what an operator sees (ferret sessions, ferret belief, ferret stats)"
"$bin/client/ferret" sessions -o wide
session=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["session_id"])' \
  "$out/trace.json")
NO_COLOR=1 "$bin/client/ferret" belief "$session" --width 60
"$bin/client/ferret" stats
echo
echo "The final belief picture is $out/belief.png, P(target) of each object over the steps"
echo "$out/trace.png; the session stays in $out/ferret.db."
