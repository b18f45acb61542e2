#!/usr/bin/env bash
# A throwaway PostgreSQL server for the tests that need one (ctest fixture "postgres").
#   pg_server.sh start DIR   initdb in a private folder under /tmp, the server on 127.0.0.1 at a free
#                            port, a database adaptune_test; writes its address to DIR/url
#   pg_server.sh stop DIR    stops it and removes its folder
# Without PostgreSQL installed, start writes no DIR/url and says so; the tests that need it then skip.
# The tests' server does not fsync (it is thrown away); ADAPTUNE_PG_DURABLE=1 keeps PostgreSQL's default
# durability (fsync, synchronous_commit on), as bench/postgres_bench.sh measures it.
# The server refuses to run as root: as root, initdb and pg_ctl run as the postgres user, on a folder it
# owns (the build tree may be in a folder postgres cannot enter, so the data folder is not there).
set -euo pipefail
cmd=${1:?start or stop}
dir=${2:?the folder for the address}
mkdir -p "$dir"

bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n 1 || true)
as_owner() {
  if [ "$(id -u)" = 0 ]; then runuser -u postgres -- "$@"; else "$@"; fi
}

case "$cmd" in
  start)
    rm -f "$dir/url"
    if [ -z "$bin" ] || [ ! -x "$bin/initdb" ]; then
      echo "pg_server.sh: PostgreSQL is not installed (Debian package postgresql): its tests will skip"
      exit 0
    fi
    if [ -f "$dir/data" ]; then "$0" stop "$dir" || true; fi
    data=$(mktemp -d /tmp/adaptune-pg.XXXXXX)
    echo "$data" >"$dir/data"
    user=$(id -un)
    if [ "$(id -u)" = 0 ]; then chown postgres: "$data"; user=postgres; fi
    as_owner "$bin/initdb" -D "$data/db" -U "$user" --auth=trust --no-sync -E UTF8 >"$data/initdb.log" 2>&1 ||
      { cat "$data/initdb.log" >&2; exit 1; }
    port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
    durability="-c fsync=off"
    [ "${ADAPTUNE_PG_DURABLE:-0}" = 1 ] && durability=""
    as_owner "$bin/pg_ctl" -D "$data/db" -l "$data/server.log" -w -t 60 \
      -o "-c listen_addresses=127.0.0.1 -p $port -k $data $durability -c max_connections=100" start >/dev/null ||
      { cat "$data/server.log" >&2; exit 1; }
    as_owner "$bin/createdb" -h 127.0.0.1 -p "$port" -U "$user" adaptune_test
    echo "postgresql://$user@127.0.0.1:$port/adaptune_test" >"$dir/url"
    echo "pg_server.sh: PostgreSQL $("$bin/postgres" --version | awk '{print $3}') at $(cat "$dir/url")"
    ;;
  stop)
    if [ -f "$dir/data" ]; then
      data=$(cat "$dir/data")
      if [ -n "$bin" ] && [ -d "$data/db" ]; then as_owner "$bin/pg_ctl" -D "$data/db" -m immediate stop >/dev/null 2>&1 || true; fi
      rm -rf "$data"
      rm -f "$dir/data" "$dir/url"
    fi
    ;;
  *) echo "pg_server.sh: start or stop" >&2; exit 2 ;;
esac
