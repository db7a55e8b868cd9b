#!/usr/bin/env bash
# The main job from a fresh Debian 12 machine: installs what is missing, builds the release
# preset and runs the most complete end-to-end run that exists today.
#
# Today that is the planner engine playing RockSample(7,8) (POMCP with tree reuse, 4,096
# simulations per move, the domain's preferred rollouts): 5 episodes, a table of the results.
# It becomes "a simulated robot finds the target through a real ferretd" when the server and
# the simulator land.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release
cmake --build --preset release --target ferret-planbench
./build/release/planner/bench/ferret-planbench --domain rocksample --size 7 --rocks 8 \
  --episodes 5 --sims 4096 --knowledge preferred --jobs "$(nproc)" "$@"
