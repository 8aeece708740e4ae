#!/usr/bin/env bash
# Reproduces the Table II-style ablation on V2V4Real: the presets on held-out training sequences
# 0026-0031 (tuned on 0000-0025), beside the single-agent AB3DMOT rows, in both protocols.
# Usage: scripts/ablation.sh [DATA_DIR (default ../shared/data)] [SPLIT: val|train]
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-${CDKF_DATA:-../shared/data}}/v2v4real/train"
SPLIT="${2:-val}"
BIN="${CDKF_BUILD_DIR:-build}/bin/cdkf"
[ -x "$BIN" ] || ./scripts/build.sh
[ -d "$DATA" ] || { echo "ablation.sh: $DATA not found (set CDKF_DATA)"; exit 1; }
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
if [ "$SPLIT" = val ]; then awk '$1 >= "0026"' "$DATA/seqmap.txt" > "$WORK/seqmap.txt"
else awk '$1 < "0026"' "$DATA/seqmap.txt" > "$WORK/seqmap.txt"; fi
field() { grep -o "\"$1\":[^,}]*" <<<"$2" | head -n1 | cut -d: -f2; }
row() {
  local name=$1; shift
  "$BIN" track "$@" --seqmap "$WORK/seqmap.txt" --out "$WORK/$name" > /dev/null
  for p in 3d ab3dmot; do
    j=$("$BIN" eval --labels "$DATA/label" --seqmap "$WORK/seqmap.txt" --results "$WORK/$name" --protocol $p --json)
    printf '| %s | %s |' "$name" "$p"
    for k in samota amota amotp mota mt ids fp fn; do printf ' %s |' "$(field $k "$j")"; done
    echo
  done
}
echo "| run | protocol | sAMOTA | AMOTA | AMOTP | MOTA | MT | IDS | FP | FN |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for preset in ab3dmot tracker-only dbscan graph-dbscan cdkf; do
  row "$preset" --det ego="$DATA/detection/ego" --det 1="$DATA/detection/1" --preset "$preset"
done
for cfg in tracker-only-learned cdkf-learned; do
  row "$cfg" --det ego="$DATA/detection/ego" --det 1="$DATA/detection/1" --config "configs/$cfg.json"
done
row ego-alone --det ego="$DATA/detection/ego" --preset ab3dmot
row agent1-alone --det 1="$DATA/detection/1" --preset ab3dmot
