# HAProxy 2.6 from Debian 12's package, with docker/haproxy.cfg mounted at
# /etc/haproxy/haproxy.cfg (docker/compose-replicas.yaml) or baked in by a ConfigMap (k8s).
FROM debian:12-slim
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends haproxy \
 && rm -rf /var/lib/apt/lists/*
USER haproxy
EXPOSE 50051
ENTRYPOINT ["/usr/sbin/haproxy", "-db", "-f", "/etc/haproxy/haproxy.cfg"]
