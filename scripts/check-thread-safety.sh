#!/usr/bin/env bash
# Clang's thread-safety analysis (-Wthread-safety, findings are errors) over the translation
# units whose locks are annotated (ABSL_GUARDED_BY, ABSL_EXCLUSIVE_LOCKS_REQUIRED, ...): the
# server, and the planner's thread team. g++ ignores the annotations; this compiles those files
# with clang 14 (front end only, -fsyntax-only) using the compile database of a configured build.
#   scripts/check-thread-safety.sh [BUILD_DIR]      default build/release
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
[ -f "$build/compile_commands.json" ] || { echo "check-thread-safety: configure $build first" >&2; exit 1; }
clang=$(command -v clang++-14 || command -v clang++ || true)
[ -n "$clang" ] || { echo "check-thread-safety: clang++ not found (scripts/install-deps.sh installs it)" >&2; exit 1; }
mapfile -t files < <(git ls-files 'server/*.cc' 'planner/internal/thread_team.cc')
python3 - "$build/compile_commands.json" "$clang" "${files[@]}" <<'PY' > /tmp/ferret-tsa-commands.$$
import json, shlex, sys, os
db, clang, files = sys.argv[1], sys.argv[2], sys.argv[3:]
root = os.getcwd()
by_file = {os.path.relpath(e["file"], root): e for e in json.load(open(db))}
for f in files:
    e = by_file.get(f)
    if e is None:
        sys.exit(f"check-thread-safety: {f} is not in the compile database; reconfigure")
    args = shlex.split(e["command"]) if "command" in e else e["arguments"]
    out, skip = [clang], False
    for a in args[1:]:
        if skip:
            skip = False
            continue
        if a in ("-o", "-MF", "-MT", "-MQ"):
            skip = True
            continue
        if a in ("-c", "-MD", "-MMD"):
            continue
        out.append(a)
    out += ["-fsyntax-only", "-Wthread-safety", "-Werror=thread-safety",
            "-Wno-unknown-warning-option", "-Wno-unused-command-line-argument"]
    print("cd " + shlex.quote(e["directory"]) + " && " + " ".join(shlex.quote(a) for a in out))
PY
status=0
xargs -P "$(nproc)" -I{} bash -c '{}' < /tmp/ferret-tsa-commands.$$ 2>&1 | tee /tmp/ferret-tsa.$$ || status=$?
rm -f /tmp/ferret-tsa-commands.$$
if [ "$status" -ne 0 ] || grep -q -E 'error:' /tmp/ferret-tsa.$$; then
  rm -f /tmp/ferret-tsa.$$
  echo "check-thread-safety: findings above" >&2
  exit 1
fi
rm -f /tmp/ferret-tsa.$$
echo "check-thread-safety: ${#files[@]} files clean"
