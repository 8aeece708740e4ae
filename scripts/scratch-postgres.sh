#!/usr/bin/env bash
# A private PostgreSQL for benchmarks and trials on this machine (Debian's `postgresql` package):
#   scripts/scratch-postgres.sh start DIR [PORT]   initdb + pg_ctl in DIR, a database `cdkf`;
#                                                  prints its URI (postgresql://...:PORT/cdkf)
#   scripts/scratch-postgres.sh stop DIR
# Durability as the README's lab deployment suggests: fsync on, synchronous_commit=off (a commit
# survives a server crash, not a power loss; like SQLite's synchronous=NORMAL in WAL mode).
# As root it runs PostgreSQL as the `postgres` user (the package creates it). Trust
# authentication on 127.0.0.1 only: not for a shared host's real data.
set -euo pipefail
usage() { echo "usage: $0 start DIR [PORT] | stop DIR" >&2; exit 2; }
[ $# -ge 2 ] || usage
cmd=$1 dir=$2 port=${3:-25432}
bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1)
[ -n "$bin" ] && [ -x "$bin/initdb" ] || { echo "$0: PostgreSQL is not installed (apt-get install postgresql)" >&2; exit 1; }
as=()
if [ "$(id -u)" = 0 ]; then as=(runuser -u postgres --); fi
case "$cmd" in
  start)
    mkdir -p "$dir"
    [ "$(id -u)" = 0 ] && chown postgres "$dir"
    if [ ! -d "$dir/data" ]; then
      "${as[@]}" "$bin/initdb" -D "$dir/data" -A trust -U postgres >"$dir/initdb.log" 2>&1 ||
        { cat "$dir/initdb.log" >&2; exit 1; }
    fi
    "${as[@]}" "$bin/pg_ctl" -D "$dir/data" -l "$dir/server.log" -w -t 60 \
      -o "-p $port -k $dir -c listen_addresses=127.0.0.1 -c synchronous_commit=off -c max_connections=100" \
      start >"$dir/pg_ctl.log" 2>&1 || { cat "$dir/server.log" >&2; exit 1; }
    "${as[@]}" "$bin/createdb" -h "$dir" -p "$port" -U postgres cdkf 2>/dev/null || true
    echo "postgresql://postgres@127.0.0.1:$port/cdkf"
    ;;
  stop)
    "${as[@]}" "$bin/pg_ctl" -D "$dir/data" -m fast -w stop >/dev/null
    ;;
  *) usage ;;
esac
