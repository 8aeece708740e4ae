#!/usr/bin/env bash
# What a late V2V link costs and what latency compensation wins back (issue 35): vehicle 1's
# detections delayed by 0, 1, 2 and 3 frames (0, 100, 200, 300 ms at V2V4Real's 10 Hz; cdkf track
# --agent-delay 1=K: frame t gets vehicle 1's boxes of frame t - K, still where they were then)
# and by a random latency of 150 ms with 50 ms jitter per capture (--agent-latency 1=150:50,
# seed 1), tracked with cdkf (compensation on, its preset), cdkf --no-latency-compensation and
# the aggregated AB3DMOT baseline, against the ego alone, on the report sequences 0026-0031,
# AB3DMOT's protocol.
#
# The "bound" rows are what perfect compensation could reach: vehicle 1's boxes in time, but none
# in the first K frames (nothing has arrived yet then); they need the Python package (build/python).
# With --simulated the same table is made on simulated scenes (cdkf simulate, profile v2v4real,
# 6 sequences of 150 frames, seed SEED, default 1), whose late boxes are those of their capture
# projected with the poses of then, as the replay of the files has them.
# Usage: scripts/latency.sh [DATA_DIR (default ../shared/data)] [FIRST-LAST (default 0026-0031)]
#        scripts/latency.sh --simulated [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD="${CDKF_BUILD_DIR:-build}"
BIN="$BUILD/bin/cdkf"
PY=/usr/bin/python3
[ -x "$BIN" ] || ./scripts/build.sh
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
if [ "${1:-}" = "--simulated" ]; then
  SEED="${2:-1}"
  "$BIN" simulate --out "$WORK/sim" --sequences 6 --frames 150 --seed "$SEED" > /dev/null
  DATA="$WORK/sim"
  RANGE="0000-9999"
  SOURCE="simulated scenes (cdkf simulate --sequences 6 --frames 150 --seed $SEED)"
else
  DATA="${1:-${CDKF_DATA:-../shared/data}}/v2v4real/train"
  RANGE="${2:-0026-0031}"
  SOURCE="sequences $RANGE"
fi
[ -d "$DATA" ] || { echo "latency.sh: $DATA not found (set CDKF_DATA)"; exit 1; }
awk -v lo="${RANGE%-*}" -v hi="${RANGE#*-}" '$1 >= lo && $1 <= hi' "$DATA/seqmap.txt" > "$WORK/seqmap.txt"
[ -s "$WORK/seqmap.txt" ] || { echo "latency.sh: no sequence in $RANGE"; exit 1; }
KEYS=(samota amota amotp mota mt ids hota idf1)
field() { grep -o "\"$1\":[^,}]*" <<<"$2" | head -n1 | cut -d: -f2; }
print_row() {  # label run json
  local key
  printf '| %s | %s |' "$1" "$2"
  for key in "${KEYS[@]}"; do printf ' %s |' "$(field "$key" "$3")"; done
  echo
}
row() {
  local label=$1 run=$2 j; shift 2
  "$BIN" track "$@" --seqmap "$WORK/seqmap.txt" --out "$WORK/out" > /dev/null
  j=$("$BIN" eval --labels "$DATA/label" --seqmap "$WORK/seqmap.txt" --results "$WORK/out" --json)
  print_row "$label" "$run" "$j"
  rm -rf "$WORK/out"
}
bound() {  # K: vehicle 1 in time, without its boxes of the first K frames of each sequence
  [ -x "$PY" ] && [ -d "$BUILD/python/cdkf" ] || return 0
  local j
  j=$(PYTHONPATH="$BUILD/python" "$PY" - "$DATA" "$WORK/seqmap.txt" "$1" <<'PYEOF'
import json, sys
import cdkf
data, seqmap, k = sys.argv[1], sys.argv[2], int(sys.argv[3])
one = cdkf.read_sequences(f"{data}/detection/1", seqmap, "detections")
for name, first, _ in cdkf.read_seqmap(seqmap):
    one[name] = one[name][one[name]["frame"] >= first + k]
ego = cdkf.read_sequences(f"{data}/detection/ego", seqmap, "detections")
tracks = cdkf.track({"ego": ego, "1": one}, seqmap, preset="cdkf")
print(json.dumps(cdkf.evaluate(tracks, f"{data}/label", seqmap), separators=(",", ":")))
PYEOF
)
  print_row "$(($1 * 100)) ms" "bound: cdkf, vehicle 1 in time after frame $1" "$j"
}
echo "$SOURCE, protocol ab3dmot"
echo "| delay | run | sAMOTA | AMOTA | AMOTP | MOTA | MT | IDS | HOTA | IDF1 |"
echo "|---|---|---|---|---|---|---|---|---|---|"
both=(--det ego="$DATA/detection/ego" --det 1="$DATA/detection/1")
for k in 0 1 2 3; do
  row "$((k * 100)) ms" "cdkf" "${both[@]}" --agent-delay "1=$k" --preset cdkf
  [ "$k" -eq 0 ] && continue
  row "$((k * 100)) ms" "cdkf, no compensation" "${both[@]}" --agent-delay "1=$k" --preset cdkf \
    --no-latency-compensation
  bound "$k"
  row "$((k * 100)) ms" "ab3dmot" "${both[@]}" --agent-delay "1=$k" --preset ab3dmot
done
row "0 ms" "ab3dmot" "${both[@]}" --preset ab3dmot
for run in "cdkf" "cdkf, no compensation" "ab3dmot"; do
  case "$run" in
    cdkf) args=(--preset cdkf) ;;
    ab3dmot) args=(--preset ab3dmot) ;;
    *) args=(--preset cdkf --no-latency-compensation) ;;
  esac
  row "150 ± 50 ms" "$run" "${both[@]}" --agent-latency 1=150:50 --latency-seed 1 "${args[@]}"
done
row "-" "ego alone (cdkf)" --det ego="$DATA/detection/ego" --preset cdkf
