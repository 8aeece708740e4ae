#!/usr/bin/env bash
# The main job: builds CDKF-Track, starts cdkf-server (Cyclone DDS on loopback, SQLite database
# out/demo/cdkf.sqlite), submits the bundled synthetic two-agent sample as two runs (the CDKF-Track
# pipeline and the aggregated AB3DMOT baseline), lists the runs, prints a summary, and stops the
# server cleanly. Run it again and the earlier runs are still in the database. It uses a DDS
# partition of its own (cdkf-demo-<user>, or $CDKF_DEMO_PARTITION), so that a demo on a shared
# host never joins, or is refused by, the lab's service on the default partition.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
BIN="${CDKF_BUILD_DIR:-build}/bin"
SAMPLE=data/sample
OUT=out/demo
mkdir -p "$OUT"
PARTITION="${CDKF_DEMO_PARTITION:-cdkf-demo-$(id -un)}"
export CDKF_IDENTITY=  # the demo's server has no client partitions
cdkf() { "$BIN/cdkf" "$@" --partition "$PARTITION"; }

"$BIN/cdkf-server" --db "$OUT/cdkf.sqlite" --partition "$PARTITION" 2> "$OUT/server.log" &
SERVER=$!
trap 'kill -TERM $SERVER 2>/dev/null || true; wait $SERVER 2>/dev/null || true' EXIT
for _ in $(seq 1 50); do
  if cdkf status --timeout 200 > /dev/null 2>&1; then break; fi
done
cdkf status

for preset in cdkf ab3dmot; do
  echo
  echo "== submit data/sample with preset $preset"
  cdkf submit --det ego=$SAMPLE/detection/ego --det 1=$SAMPLE/detection/1 \
    --labels $SAMPLE/label --seqmap $SAMPLE/seqmap.txt --preset $preset --name "demo-$preset"
done
echo
echo "== runs in $OUT/cdkf.sqlite"
cdkf runs
LAST=$(cdkf runs --json | grep -o '"id":[0-9]*' | tail -n 1 | cut -d: -f2)
echo
echo "== summary of run $LAST"
cdkf summary "$LAST"
kill -TERM $SERVER
wait $SERVER || true
trap - EXIT
echo
echo "server log ($OUT/server.log):"
cat "$OUT/server.log"
