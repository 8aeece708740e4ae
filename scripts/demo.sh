#!/usr/bin/env bash
# The main job: builds CDKF-Track, starts cdkf-server (Cyclone DDS on loopback, SQLite database
# out/demo/cdkf.sqlite), submits the bundled synthetic two-agent sample as two runs (the CDKF-Track
# pipeline and the aggregated AB3DMOT baseline), lists the runs, prints a summary, and stops the
# server cleanly. Run it again and the earlier runs are still in the database.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
BIN="${CDKF_BUILD_DIR:-build}/bin"
SAMPLE=data/sample
OUT=out/demo
mkdir -p "$OUT"

"$BIN/cdkf-server" --db "$OUT/cdkf.sqlite" 2> "$OUT/server.log" &
SERVER=$!
trap 'kill -TERM $SERVER 2>/dev/null || true; wait $SERVER 2>/dev/null || true' EXIT
for _ in $(seq 1 50); do
  if "$BIN/cdkf" status --timeout 200 > /dev/null 2>&1; then break; fi
done
"$BIN/cdkf" status

for preset in cdkf ab3dmot; do
  echo
  echo "== submit data/sample with preset $preset"
  "$BIN/cdkf" submit --det ego=$SAMPLE/detection/ego --det 1=$SAMPLE/detection/1 \
    --labels $SAMPLE/label --seqmap $SAMPLE/seqmap.txt --preset $preset --name "demo-$preset"
done
echo
echo "== runs in $OUT/cdkf.sqlite"
"$BIN/cdkf" runs
LAST=$("$BIN/cdkf" runs --json | grep -o '"id":[0-9]*' | tail -n 1 | cut -d: -f2)
echo
echo "== summary of run $LAST"
"$BIN/cdkf" summary "$LAST"
kill -TERM $SERVER
wait $SERVER || true
trap - EXIT
echo
echo "server log ($OUT/server.log):"
cat "$OUT/server.log"
