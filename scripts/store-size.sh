#!/usr/bin/env bash
# What runs take in the SQLite run store: starts cdkf-server on a new database in a temporary
# folder, submits the same data set RUNS times (default 2) and prints, after each run, the bytes
# the database grew by and the bytes per frame, then the size of each table (SQLite's dbstat).
# Usage: scripts/store-size.sh [DATA_DIR] [RUNS]   (DATA_DIR in the V2V4Real layout; default
# ../shared/data/v2v4real/train, else data/sample). Needs build/bin and the sqlite3 shell.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-}"
if [ -z "$DATA" ]; then
  if [ -d ../shared/data/v2v4real/train ]; then DATA=../shared/data/v2v4real/train; else DATA=data/sample; fi
fi
RUNS="${2:-2}"
B=build/bin
for f in "$B/cdkf-server" "$B/cdkf"; do
  [ -x "$f" ] || { echo "store-size: $f missing (build first: ./scripts/build.sh)" >&2; exit 2; }
done
command -v sqlite3 > /dev/null || { echo "store-size: the sqlite3 shell is missing (apt-get install sqlite3)" >&2; exit 2; }
dets=()
for a in "$DATA"/detection/*/; do
  name="$(basename "$a")"
  [ "$name" = ego ] && dets=(--det "ego=$a" "${dets[@]}") || dets+=(--det "$name=$a")
done
tmp="$(mktemp -d)"
partition="cdkf-store-size-$$"
"$B/cdkf-server" --db "$tmp/runs.db" --partition "$partition" > "$tmp/server.log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null; wait $server 2>/dev/null; rm -rf "$tmp"' EXIT
size() { sqlite3 "$tmp/runs.db" "PRAGMA wal_checkpoint(TRUNCATE);" > /dev/null; stat -c %s "$tmp/runs.db"; }
for _ in $(seq 1 50); do "$B/cdkf" status --partition "$partition" --timeout 500 > /dev/null 2>&1 && break; sleep 0.2; done
before=$(size)
echo "data: $DATA ($(( ${#dets[@]} / 2 )) agents), empty database: $before bytes"
for i in $(seq 1 "$RUNS"); do
  "$B/cdkf" submit "${dets[@]}" --labels "$DATA/label" --seqmap "$DATA/seqmap.txt" --preset cdkf \
    --name "store-size-$i" --partition "$partition" --timeout 20000 --json > "$tmp/submit.json"
  frames=$(sqlite3 "$tmp/runs.db" "SELECT frames FROM runs ORDER BY id DESC LIMIT 1")
  now=$(size)
  awk -v i="$i" -v g="$((now - before))" -v f="$frames" -v t="$now" \
    'BEGIN { printf "run %d: %d frames, database +%d bytes (%.2f MB, %.0f bytes/frame), %d bytes in all\n", i, f, g, g / 1e6, g / f, t }'
  before=$now
done
echo "tables and indexes [bytes]:"
sqlite3 "$tmp/runs.db" "SELECT name, sum(pgsize) FROM dbstat GROUP BY name ORDER BY 2 DESC" | column -t -s '|'
