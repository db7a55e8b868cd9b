#!/bin/sh
# kubectl apply --dry-run=client --validate=false -k docker/k8s against fake_kube_api.py: the
# manifests parse, kustomize builds them, and kubectl maps every object to a kind.
# Usage: k8s_dry_run.sh KUBECTL SOURCE_DIR
set -eu
kubectl=$1
src=$2
dir=$(mktemp -d)
trap 'kill $api 2>/dev/null; rm -rf "$dir"' EXIT
python3 "$src/tests/client/deploy/fake_kube_api.py" > "$dir/port" &
api=$!
for _ in $(seq 50); do [ -s "$dir/port" ] && break; sleep 0.1; done
out=$("$kubectl" --server "http://127.0.0.1:$(cat "$dir/port")" apply --dry-run=client \
  --validate=false -k "$src/docker/k8s" 2>&1) || { echo "$out"; exit 1; }
echo "$out"
for object in configmap/ferret-proxy-config secret/ferret-secrets service/ferret service/ferretd \
    deployment.apps/ferret-proxy deployment.apps/ferretd poddisruptionbudget.policy/ferretd; do
  echo "$out" | grep -q "^$object.* created (dry run)$" || { echo "missing: $object"; exit 1; }
done
