# The replicas: each pod runs as replica $(POD_NAME) (unique while it lives; a pod that is
# replaced comes back under another name, and its sessions move to whichever replica the
# proxy routes them to: at once, since the old pod's database connections are gone).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ferretd
  labels: {app.kubernetes.io/name: ferretd, app.kubernetes.io/part-of: ferret}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: ferretd}
  template:
    metadata:
      labels: {app.kubernetes.io/name: ferretd, app.kubernetes.io/part-of: ferret}
    spec:
      # A step in flight gets drain_seconds to finish on SIGTERM.
      terminationGracePeriodSeconds: 20
      containers:
        - name: ferretd
          image: ferret:latest
          args:
            - --listen=0.0.0.0:50051
            - --store=$(FERRET_STORE)
            - --replica-id=$(POD_NAME)
            - --lease-seconds=5
            - --token-file=/run/secrets/ferret/tokens
            - --metrics-listen=0.0.0.0:9464
            - --drain-seconds=10
          env:
            - name: POD_NAME
              valueFrom: {fieldRef: {fieldPath: metadata.name}}
            - name: FERRET_STORE
              valueFrom: {secretKeyRef: {name: ferret-secrets, key: store-url}}
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9464}
          # gRPC's health service: NOT_SERVING until the replica is ready, and while draining.
          readinessProbe:
            grpc: {port: 50051}
            periodSeconds: 2
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 50051}
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 4Gi}
          volumeMounts:
            - {name: secrets, mountPath: /run/secrets/ferret, readOnly: true}
      volumes:
        - name: secrets
          secret:
            secretName: ferret-secrets
            items: [{key: tokens, path: tokens}]
---
# Headless: the proxy resolves every ready replica's address through it.
apiVersion: v1
kind: Service
metadata:
  name: ferretd
  labels: {app.kubernetes.io/name: ferretd, app.kubernetes.io/part-of: ferret}
spec:
  clusterIP: None
  selector: {app.kubernetes.io/name: ferretd}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
    - {name: metrics, port: 9464, targetPort: metrics}
---
# A node drain takes one replica at a time: the others take its sessions over.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: ferretd
  labels: {app.kubernetes.io/part-of: ferret}
spec:
  minAvailable: 2
  selector:
    matchLabels: {app.kubernetes.io/name: ferretd}
