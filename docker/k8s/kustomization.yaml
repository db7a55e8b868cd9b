# ferretd replicas on a shared PostgreSQL store behind HAProxy (README "Replicas"):
#   kubectl apply -k docker/k8s        (after filling in secret.yaml)
# PostgreSQL itself is not deployed here: point the Secret's store URL at a managed or
# operator-run PostgreSQL 15.
resources:
  - secret.yaml
  - ferretd.yaml
  - proxy.yaml
configMapGenerator:
  - name: ferret-proxy-config
    files:
      - haproxy.cfg=haproxy-k8s.cfg
