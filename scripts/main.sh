#!/usr/bin/env bash
# The main job from a fresh Debian 12 machine: installs what is missing, builds the release
# preset and runs the most complete end-to-end run that exists today.
#
# Today that is a simulated robot searching the hidden_1 scene (a cup behind a U of boxes) with
# GPOMCP on the measurement-level world, step by step, then a short table over three scenes.
# It becomes "a simulated robot finds the target through a real ferretd" when the server and
# the sensor-level simulator land.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release
cmake --build --preset release --target ferret-searchbench
bench=./build/release/planner/bench/ferret-searchbench
echo "== one search, step by step (scenes/hidden_1.yaml, GPOMCP, 2000 simulations per step)"
"$bench" --scenes scenes/hidden_1.yaml --planners gpomcp --trials 1 --budget-sims 2000 \
  --jobs 1 --trace 2>&1
echo
echo "== GPOMCP and POMCP_f over three scenes, 5 trials each"
"$bench" --scenes scenes/table_4.yaml scenes/table_10.yaml scenes/hidden_2.yaml \
  --planners gpomcp,pomcp_f --trials 5 --budget-sims 2000 --jobs "$(nproc)" "$@"
