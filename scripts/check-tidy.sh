#!/usr/bin/env bash
# Runs clang-tidy (.clang-tidy's allow-list, findings are errors) over the project's own
# translation units, using the compile database of a configured build directory.
#   scripts/check-tidy.sh [BUILD_DIR]      default build/release
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
[ -f "$build/compile_commands.json" ] || { echo "check-tidy: configure $build first" >&2; exit 1; }
mapfile -t files < <(git ls-files 'world/*.cc' 'planner/*.cc' 'perception/*.cc' 'sim/*.cc' \
                                  'server/*.cc' 'client/*.cc' 'tests/*.cc')
[ ${#files[@]} -gt 0 ] || exit 0
# clang-tidy 14 does not know two of g++ 12's flags; drop them from the compile commands.
printf '%s\n' "${files[@]}" |
  xargs -P "$(nproc)" -n 4 clang-tidy --quiet -p "$build" \
    --extra-arg=-Wno-unknown-warning-option --extra-arg=-Wno-unused-command-line-argument 2>&1 |
  grep -v -E '^[0-9]+ warnings? generated|^Suppressed [0-9]+ warnings|^Use -header-filter|^Use -system-headers' |
  tee /tmp/ferret-tidy.$$ || true
if grep -q -E 'Stack dump|PLEASE submit a bug report' /tmp/ferret-tidy.$$; then
  rm -f /tmp/ferret-tidy.$$
  echo "check-tidy: clang-tidy crashed (see the stack dump above); its files were not checked" >&2
  exit 1
fi
if grep -q -E '(warning|error):' /tmp/ferret-tidy.$$; then
  rm -f /tmp/ferret-tidy.$$
  echo "check-tidy: findings above" >&2
  exit 1
fi
rm -f /tmp/ferret-tidy.$$
echo "check-tidy: ${#files[@]} files clean"
