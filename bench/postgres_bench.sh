#!/usr/bin/env bash
# The PostgreSQL knowledge base against SQLite (BENCHMARKS.md), on a throwaway local server with
# PostgreSQL's default durability (fsync and synchronous_commit on; tests/pg_server.sh):
#   bench/postgres_bench.sh [BUILD_DIR]
# 1. trials journaled per second, one commit each and in batches of 1000, both back ends in one run
#    (build/bench/database_bench);
# 2. a 12-region campaign on the built-in antenna: its wall time on SQLite with --jobs 1 and --jobs 2,
#    and on PostgreSQL with one and two `campaign --worker` processes; three rounds alternated, medians.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$root/build}" && pwd)
adaptune=$build/adaptune
work=$(mktemp -d)
trap '"$root/tests/pg_server.sh" stop "$work/pg" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
ADAPTUNE_PG_DURABLE=1 "$root/tests/pg_server.sh" start "$work/pg"
url=$(cat "$work/pg/url")
[ -n "$url" ] || { echo "postgres_bench.sh: no PostgreSQL server" >&2; exit 1; }
psql() { command psql "$url" -qAt -v ON_ERROR_STOP=1 -c "SET client_min_messages = warning; $1"; }

echo "== trials journaled"
psql "CREATE SCHEMA bench_commit; CREATE SCHEMA bench_batch"
ADAPTUNE_BENCH_PG=$url "$build/bench/database_bench" --benchmark_filter='^BM_Trials' \
  --benchmark_repetitions=5 --benchmark_report_aggregates_only=true 2>&1 | grep -E "median|Benchmark"

echo "== a 12-region campaign (seconds)"
cd "$work"
printf 'name = "ant"\nbase = "builtin"\n[grid]\n"plant.modes[0].frequency" = [1.1, 1.2, 1.3, 1.4]\n"reference.omega" = [1.3, 1.5, 1.7]\n' >c.toml
now() { date +%s.%N; }
declare -A times
for round in 1 2 3; do
  for how in sqlite-1 sqlite-2 pg-1 pg-2; do
    rm -f kb.sqlite kb.sqlite-wal kb.sqlite-shm
    psql "DROP SCHEMA IF EXISTS c CASCADE; CREATE SCHEMA c"
    db="$url?options=-csearch_path%3Dc"
    t0=$(now)
    case $how in
      sqlite-1) "$adaptune" campaign c.toml --db kb.sqlite >/dev/null 2>&1 ;;
      sqlite-2) "$adaptune" campaign c.toml --db kb.sqlite --jobs 2 >/dev/null 2>&1 ;;
      pg-1) "$adaptune" campaign c.toml --worker --db "$db" >/dev/null 2>&1 ;;
      pg-2) "$adaptune" campaign c.toml --worker --db "$db" >/dev/null 2>&1 &
            "$adaptune" campaign c.toml --worker --db "$db" >/dev/null 2>&1; wait ;;
    esac
    t1=$(now); times[$how]="${times[$how]:-} $(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')"
  done
done
for how in sqlite-1 sqlite-2 pg-1 pg-2; do
  median=$(echo ${times[$how]} | tr ' ' '\n' | sort -g | sed -n 2p)
  echo "$how: median $median (rounds:${times[$how]})"
done
