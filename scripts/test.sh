#!/usr/bin/env bash
# The whole test suite from a fresh Debian 12 machine: installs what is missing, builds the
# release preset with warnings as errors, checks formatting, clang-tidy and clang's thread-safety
# analysis, runs ctest.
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
echo "test.sh: finished in $((SECONDS - start)) s"
