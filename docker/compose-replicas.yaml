# Three ferretd replicas sharing a PostgreSQL store behind HAProxy, and a simulated robot
# through the proxy:  docker compose -f docker/compose-replicas.yaml up --build
# Stop a replica (docker compose -f docker/compose-replicas.yaml kill ferretd-2) and its
# sessions continue on the others: the proxy routes each session by its x-ferret-session
# header (consistent hashing, docker/haproxy.cfg) and the replica it now routes to takes it
# over from the store (README "Replicas"). Robots and tools talk to the proxy only.
x-ferretd: &ferretd
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: ferret:latest
  depends_on:
    postgres:
      condition: service_healthy
services:
  postgres:
    build:
      context: postgres
    image: ferret-postgres:latest
    environment:
      # The cluster's superuser is "ferret"; replace the password (and use a secret) outside a
      # trial setup.
      FERRET_DB_PASSWORD: ferret
    volumes:
      - ferret-postgres:/var/lib/postgresql/data
  ferretd-1:
    <<: *ferretd
    command: ["--listen", "0.0.0.0:50051", "--store", "postgresql://ferret:ferret@postgres:5432/ferret",
              "--replica-id", "ferretd-1", "--metrics-listen", "0.0.0.0:9464", "--allow-insecure-remote"]
  ferretd-2:
    <<: *ferretd
    command: ["--listen", "0.0.0.0:50051", "--store", "postgresql://ferret:ferret@postgres:5432/ferret",
              "--replica-id", "ferretd-2", "--metrics-listen", "0.0.0.0:9464", "--allow-insecure-remote"]
  ferretd-3:
    <<: *ferretd
    command: ["--listen", "0.0.0.0:50051", "--store", "postgresql://ferret:ferret@postgres:5432/ferret",
              "--replica-id", "ferretd-3", "--metrics-listen", "0.0.0.0:9464", "--allow-insecure-remote"]
  proxy:
    build:
      context: haproxy
    image: ferret-haproxy:latest
    depends_on: [ferretd-1, ferretd-2, ferretd-3]
    environment:
      FERRET_PROXY_LISTEN: "0.0.0.0:50051"
      FERRET_REPLICA_1: "ferretd-1:50051"
      FERRET_REPLICA_2: "ferretd-2:50051"
      FERRET_REPLICA_3: "ferretd-3:50051"
    ports:
      - "50051:50051"
    volumes:
      - ./haproxy.cfg:/etc/haproxy/haproxy.cfg:ro
  robot-shelf:
    image: ferret:latest
    depends_on: [proxy]
    entrypoint: ["ferret-sim"]
    command: ["--server", "proxy:50051", "--scene", "/opt/ferret/scenes/shelf_2.yaml",
              "--mode", "measurement", "--budget-seconds", "1", "--json"]
volumes:
  ferret-postgres:
