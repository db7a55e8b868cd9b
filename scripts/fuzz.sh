#!/usr/bin/env bash
# Builds the libFuzzer targets (the fuzz preset: clang 14, ASan + UBSan), writes their seed
# corpora from the scene suite (ferret-fuzz-seeds), and runs each target for SECONDS (default 60),
# FERRET_FUZZ_JOBS at a time (default 2). The corpus grows in build/fuzz/corpus/<target> across runs; a crash, leak or
# timeout is written to build/fuzz/findings/<target>/ and makes the script fail.
#   scripts/fuzz.sh [SECONDS] [TARGET ...]     targets: session_config_fuzz observation_fuzz
#                                              sensor_frame_fuzz scene_yaml_fuzz snapshot_fuzz
#                                              ros_message_fuzz (built when ROS is)
# A finding replays with build/fuzz/fuzz/<target> <file>; each one becomes a regression test.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
targets=("$@")
cmake --preset fuzz > /dev/null
cmake --build --preset fuzz --target ferret_fuzz
if [ ${#targets[@]} -eq 0 ]; then
  targets=(session_config_fuzz observation_fuzz sensor_frame_fuzz scene_yaml_fuzz snapshot_fuzz)
  # The ROS bridge's conversions, when ROS is installed (client/ros).
  [ -x build/fuzz/fuzz/ros_message_fuzz ] && targets+=(ros_message_fuzz)
fi
out=build/fuzz
rm -rf "$out/seeds"
"$out/fuzz/ferret-fuzz-seeds" "$out/seeds"

run_one() {
  local target=$1 seconds=$2 out=$3
  mkdir -p "$out/corpus/$target" "$out/findings/$target" "$out/seeds/$target"
  local log="$out/findings/$target.log"
  # -timeout: one input running 30 s is a stall; -rss_limit_mb: one input costing 4 GiB is a
  # finding (the server's limits must keep every request far below it).
  if "$out/fuzz/$target" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=4096 \
      -print_final_stats=1 -artifact_prefix="$out/findings/$target/" \
      "$out/corpus/$target" "$out/seeds/$target" > "$log" 2>&1; then
    local runs rate
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
    rate=$(grep -o 'exec/s: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || echo 0)
    echo "fuzz: $target: ${runs} runs in ${seconds} s (${rate} exec/s at the end), no finding"
  else
    echo "fuzz: $target: FINDING (see $log and $out/findings/$target/)" >&2
    grep -E 'ERROR|SUMMARY|==[0-9]+==' "$log" | head -5 >&2 || true
    return 1
  fi
}
export -f run_one
printf '%s\n' "${targets[@]}" | xargs -P "${FERRET_FUZZ_JOBS:-2}" -I{} bash -c 'run_one "$@"' _ {} "$seconds" "$out"
