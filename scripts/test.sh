#!/usr/bin/env bash
# The whole test suite from a fresh Debian 12 machine: installs what is missing, builds the
# release preset with warnings as errors, checks formatting, clang-tidy and clang's thread-safety
# analysis, runs ctest, then builds the libFuzzer targets and runs each for FERRET_FUZZ_SECONDS
# (default 60; 0 skips them).
# .ci/run calls exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$SECONDS
scripts/install-deps.sh
cmake --preset release
cmake --build --preset release
scripts/check-format.sh
scripts/check-tidy.sh build/release
scripts/check-thread-safety.sh build/release
ctest --preset release -j "$(nproc)"
fuzz_seconds=${FERRET_FUZZ_SECONDS:-60}
# All five at once: each still runs its 60 s, and CI waits one minute instead of three.
if [ "$fuzz_seconds" -gt 0 ]; then FERRET_FUZZ_JOBS=${FERRET_FUZZ_JOBS:-6} scripts/fuzz.sh "$fuzz_seconds"; fi
echo "test.sh: finished in $((SECONDS - start)) s"
