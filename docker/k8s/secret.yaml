# What the replicas must not have in plain manifests: the store's URL (with its password) and
# the bearer tokens (ferretd --token-file format: one "robot|operator NAME TOKEN" per line).
# Replace both values before applying.
apiVersion: v1
kind: Secret
metadata:
  name: ferret-secrets
  labels: {app.kubernetes.io/part-of: ferret}
type: Opaque
stringData:
  store-url: "postgresql://ferret:CHANGE-ME@postgres.example.internal:5432/ferret"
  tokens: |
    robot robot-1 CHANGE-ME-robot-token
    operator alice CHANGE-ME-operator-token
