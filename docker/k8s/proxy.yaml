# HAProxy in front of the replicas, routing each session by its x-ferret-session header
# (haproxy-k8s.cfg). Robots, tools and operators use the Service ferret (port 50051).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ferret-proxy
  labels: {app.kubernetes.io/name: ferret-proxy, app.kubernetes.io/part-of: ferret}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: ferret-proxy}
  template:
    metadata:
      labels: {app.kubernetes.io/name: ferret-proxy, app.kubernetes.io/part-of: ferret}
    spec:
      containers:
        - name: haproxy
          image: ferret-haproxy:latest
          ports:
            - {name: grpc, containerPort: 50051}
          readinessProbe:
            tcpSocket: {port: grpc}
            periodSeconds: 2
          volumeMounts:
            - {name: config, mountPath: /etc/haproxy, readOnly: true}
      volumes:
        - name: config
          configMap: {name: ferret-proxy-config}
---
apiVersion: v1
kind: Service
metadata:
  name: ferret
  labels: {app.kubernetes.io/name: ferret-proxy, app.kubernetes.io/part-of: ferret}
spec:
  selector: {app.kubernetes.io/name: ferret-proxy}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
