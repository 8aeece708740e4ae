#!/usr/bin/env bash
# The main job, offline for now: builds CDKF-Track, tracks the bundled synthetic two-agent sample
# with the CDKF-Track pipeline, the aggregated AB3DMOT baseline and the ego alone, and evaluates
# every run with AB3DMOT's metrics in both protocols. Results land in out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
BIN="${CDKF_BUILD_DIR:-build}/bin"
SAMPLE=data/sample
OUT=out/demo
rm -rf "$OUT"
"$BIN/cdkf" track --det ego=$SAMPLE/detection/ego --det 1=$SAMPLE/detection/1 \
  --seqmap $SAMPLE/seqmap.txt --preset ab3dmot --mode aggregate --out $OUT/aggregated
"$BIN/cdkf" track --det ego=$SAMPLE/detection/ego --seqmap $SAMPLE/seqmap.txt \
  --preset ab3dmot --mode single --out $OUT/ego
"$BIN/cdkf" track --det ego=$SAMPLE/detection/ego --det 1=$SAMPLE/detection/1 \
  --seqmap $SAMPLE/seqmap.txt --preset cdkf --out $OUT/cdkf
for run in cdkf aggregated ego; do
  for protocol in ab3dmot 3d; do
    echo
    echo "== $run, protocol $protocol"
    "$BIN/cdkf" eval --labels $SAMPLE/label --seqmap $SAMPLE/seqmap.txt --results $OUT/$run \
      --protocol $protocol
  done
done
