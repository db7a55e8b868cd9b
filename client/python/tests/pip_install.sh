#!/bin/sh
# `pip install client/python` as the README gives it, offline, into a throw-away venv over
# Debian's packages: the stubs are generated from proto/ and the installed package imports.
# Runs on a copy of the sources so that the in-tree build leaves nothing behind.
set -eu
src=$(cd "$(dirname "$0")/../../.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/repo/client"
cp -r "$src/proto" "$tmp/repo/proto"
cp -r "$src/client/python" "$tmp/repo/client/python"
rm -rf "$tmp/repo/client/python/build" "$tmp/repo/client/python/"*.egg-info
/usr/bin/python3 -m venv --system-site-packages "$tmp/venv"
"$tmp/venv/bin/pip" install --quiet --no-index --no-build-isolation "$tmp/repo/client/python"
cd "$tmp"
"$tmp/venv/bin/python" -c '
import ferret, ferret.v1.service_pb2_grpc as grpc_stubs
assert ferret.__file__.startswith("'"$tmp"'/venv/"), ferret.__file__
assert hasattr(grpc_stubs, "FerretStub")
print("installed", ferret.__version__, "from", ferret.__file__)
'
