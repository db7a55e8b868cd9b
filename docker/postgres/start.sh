#!/bin/sh
# Initialises the cluster on first start (superuser ferret, database ferret), then runs it.
set -eu
bin=/usr/lib/postgresql/15/bin
if [ ! -s "$PGDATA/PG_VERSION" ]; then
  pw=$(mktemp)
  printf '%s\n' "${FERRET_DB_PASSWORD:?set FERRET_DB_PASSWORD}" > "$pw"
  "$bin/initdb" -D "$PGDATA" -U ferret --pwfile="$pw" -A scram-sha-256
  rm -f "$pw"
  echo "host all all 0.0.0.0/0 scram-sha-256" >> "$PGDATA/pg_hba.conf"
  "$bin/pg_ctl" -D "$PGDATA" -o "-c listen_addresses=127.0.0.1" -w start
  PGPASSWORD="$FERRET_DB_PASSWORD" "$bin/createdb" -h 127.0.0.1 -U ferret ferret
  "$bin/pg_ctl" -D "$PGDATA" -w stop
fi
exec "$bin/postgres" -D "$PGDATA" -c listen_addresses='*'
