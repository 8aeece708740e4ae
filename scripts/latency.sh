#!/usr/bin/env bash
# What a late V2V link costs (issue 35): vehicle 1's detections delayed by 0, 1, 2 and 3 frames
# (0, 100, 200, 300 ms at V2V4Real's 10 Hz; cdkf track --agent-delay 1=K: frame t gets vehicle
# 1's boxes of frame t - K, still where they were then), tracked with cdkf and with the
# aggregated AB3DMOT baseline, against the ego alone, on the report sequences 0026-0031, AB3DMOT's
# protocol. Latency compensation is not built yet: these are the uncompensated rows.
# Usage: scripts/latency.sh [DATA_DIR (default ../shared/data)] [FIRST-LAST (default 0026-0031)]
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-${CDKF_DATA:-../shared/data}}/v2v4real/train"
RANGE="${2:-0026-0031}"
BIN="${CDKF_BUILD_DIR:-build}/bin/cdkf"
[ -x "$BIN" ] || ./scripts/build.sh
[ -d "$DATA" ] || { echo "latency.sh: $DATA not found (set CDKF_DATA)"; exit 1; }
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
awk -v lo="${RANGE%-*}" -v hi="${RANGE#*-}" '$1 >= lo && $1 <= hi' "$DATA/seqmap.txt" > "$WORK/seqmap.txt"
[ -s "$WORK/seqmap.txt" ] || { echo "latency.sh: no sequence in $RANGE"; exit 1; }
field() { grep -o "\"$1\":[^,}]*" <<<"$2" | head -n1 | cut -d: -f2; }
row() {
  local label=$1 run=$2 j key; shift 2
  "$BIN" track "$@" --seqmap "$WORK/seqmap.txt" --out "$WORK/out" > /dev/null
  j=$("$BIN" eval --labels "$DATA/label" --seqmap "$WORK/seqmap.txt" --results "$WORK/out" --json)
  printf '| %s | %s |' "$label" "$run"
  for key in samota amota amotp mota mt ids hota idf1; do printf ' %s |' "$(field $key "$j")"; done
  echo
  rm -rf "$WORK/out"
}
echo "sequences $RANGE, protocol ab3dmot"
echo "| delay | run | sAMOTA | AMOTA | AMOTP | MOTA | MT | IDS | HOTA | IDF1 |"
echo "|---|---|---|---|---|---|---|---|---|---|"
both=(--det ego="$DATA/detection/ego" --det 1="$DATA/detection/1")
for k in 0 1 2 3; do
  for preset in cdkf ab3dmot; do
    row "$((k * 100)) ms" "$preset" "${both[@]}" --agent-delay "1=$k" --preset "$preset"
  done
done
row "-" "ego alone (cdkf)" --det ego="$DATA/detection/ego" --preset cdkf
