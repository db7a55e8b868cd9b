# PostgreSQL 15 from Debian 12's package for docker/compose-replicas.yaml: a cluster with the
# superuser "ferret" (password from FERRET_DB_PASSWORD) and the database "ferret", listening
# on all addresses with password authentication. ferretd creates its tables on first use.
FROM debian:12-slim
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends postgresql-15 \
 && rm -rf /var/lib/apt/lists/*
COPY start.sh /usr/local/bin/ferret-postgres
USER postgres
ENV PGDATA=/var/lib/postgresql/data
EXPOSE 5432
HEALTHCHECK --interval=5s --timeout=3s CMD ["/usr/lib/postgresql/15/bin/pg_isready", "-h", "127.0.0.1"]
ENTRYPOINT ["/usr/local/bin/ferret-postgres"]
