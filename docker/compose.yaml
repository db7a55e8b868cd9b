# ferretd with a few simulated robots:  docker compose -f docker/compose.yaml up --build
# The store lives in the named volume "ferret-store"; the robots wait for ferretd's health.
# Prometheus scrapes ferretd's metrics (http://localhost:9090); import
# docker/grafana-dashboard.json into a Grafana that reads that Prometheus.
services:
  ferretd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: ferret:latest
    ports:
      - "50051:50051"
    volumes:
      - ferret-store:/var/lib/ferret
    # For production: mount a token file and TLS files and use
    #   command: ["--listen", "0.0.0.0:50051", "--store", "/var/lib/ferret/ferret.db",
    #             "--token-file", "/run/secrets/ferret-tokens",
    #             "--tls-cert", "/run/secrets/tls.crt", "--tls-key", "/run/secrets/tls.key"]
  robot-table:
    image: ferret:latest
    depends_on:
      ferretd:
        condition: service_healthy
    entrypoint: ["ferret-sim"]
    command: ["--server", "ferretd:50051", "--scene", "/opt/ferret/scenes/table_6.yaml",
              "--mode", "measurement", "--budget-seconds", "1", "--json"]
  robot-hidden:
    image: ferret:latest
    depends_on:
      ferretd:
        condition: service_healthy
    entrypoint: ["ferret-sim"]
    command: ["--server", "ferretd:50051", "--scene", "/opt/ferret/scenes/hidden_2.yaml",
              "--mode", "measurement", "--planner", "pomcp_f", "--budget-seconds", "1", "--json"]
  prometheus:
    build:
      context: prometheus
    image: ferret-prometheus:latest
    depends_on:
      - ferretd
    ports:
      - "9090:9090"
    volumes:
      - ./prometheus/prometheus.yml:/etc/prometheus/prometheus.yml:ro
volumes:
  ferret-store:
