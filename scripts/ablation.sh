#!/usr/bin/env bash
# Reports every preset on V2V4Real in both protocols, on the tuning sequences 0000-0025 ("train",
# where every parameter was chosen) and on the held-out sequences 0026-0031 ("val", the report
# set): the Table II rows (tracker-only, dbscan, graph-dbscan, cdkf-paper), the project's cdkf,
# the track-level cascades, the HybridTrack-only row with the learned filter, and the aggregated
# and single-agent AB3DMOT baselines.
# With "cv" among the splits it also prints 4-fold cross-validation over 0000-0025 (cdkf cv, seed
# 1: mean ± spread per metric; the error model and the learned filter refitted on each fold's
# training part, which trains the filter four times: 10-15 minutes on 2 cores).
# Usage: scripts/ablation.sh [DATA_DIR (default ../shared/data)] [SPLITS: "train val cv"
#        (default), any of train, val, cv]
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-${CDKF_DATA:-../shared/data}}/v2v4real/train"
SPLITS="${2:-train val cv}"
BIN="${CDKF_BUILD_DIR:-build}/bin/cdkf"
[ -x "$BIN" ] || ./scripts/build.sh
[ -d "$DATA" ] || { echo "ablation.sh: $DATA not found (set CDKF_DATA)"; exit 1; }
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
awk '$1 < "0026"' "$DATA/seqmap.txt" > "$WORK/train.txt"
awk '$1 >= "0026"' "$DATA/seqmap.txt" > "$WORK/val.txt"
field() { grep -o "\"$1\":[^,}]*" <<<"$2" | head -n1 | cut -d: -f2; }
row() {
  local split=$1 name=$2; shift 2
  "$BIN" track "$@" --seqmap "$WORK/$split.txt" --out "$WORK/$split-$name" > /dev/null
  for p in ab3dmot 3d; do
    j=$("$BIN" eval --labels "$DATA/label" --seqmap "$WORK/$split.txt" --results "$WORK/$split-$name" \
        --protocol $p --json)
    printf '| %s | %s | %s |' "$split" "$name" "$p"
    for k in samota amota amotp mota motp mt ids fp fn coverage hota deta assa idf1; do
      printf ' %s |' "$(field $k "$j")"
    done
    echo
  done
}
echo "| split | run | protocol | sAMOTA | AMOTA | AMOTP | MOTA | MOTP | MT | IDS | FP | FN | coverage | HOTA | DetA | AssA | IDF1 |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
both=(--det ego="$DATA/detection/ego" --det 1="$DATA/detection/1")
for split in $SPLITS; do
  [ "$split" = cv ] && continue
  for preset in ab3dmot tracker-only dbscan graph-dbscan cdkf-paper cdkf cascade-fixed cascade; do
    row "$split" "$preset" "${both[@]}" --preset "$preset"
  done
  row "$split" tracker-only-learned "${both[@]}" --config configs/tracker-only-learned.json
  row "$split" ego-alone --det ego="$DATA/detection/ego" --preset ab3dmot
  row "$split" agent1-alone --det 1="$DATA/detection/1" --preset ab3dmot
done
if [[ " $SPLITS " == *" cv "* ]]; then
  echo
  echo "4-fold cross-validation over 0000-0025 (cdkf cv --folds 4 --seed 1):"
  presets=()
  for p in ab3dmot tracker-only dbscan graph-dbscan cdkf-paper cdkf cascade-fixed cascade; do
    presets+=(--preset "$p")
  done
  "$BIN" cv --data "$DATA" --sequences 0000-0025 --folds 4 --seed 1 "${presets[@]}" \
    --config configs/tracker-only-learned.json --agents ego,1 2> "$WORK/cv.log" ||
    { cat "$WORK/cv.log" >&2; exit 1; }
fi
