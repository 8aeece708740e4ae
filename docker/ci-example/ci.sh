#!/usr/bin/env bash
# A CI job in plain shell: build the CDKF-Track image, run the tracker on a mounted data set,
# gate the result against thresholds and a stored baseline, and keep the reports as artefacts.
#
#   docker/ci-example/ci.sh [DATA_DIR] [BASELINE_JSON] [REPORT_DIR]
#
# DATA_DIR is a data set in the V2V4Real layout (detection/<agent>/, label/, seqmap.txt;
# default: the committed synthetic sample). The exit code is the gate's: 0 pass, 1 a gate failed,
# 2 bad input. With CDKF_CI_NO_DOCKER=1 the same entrypoint runs from a checkout's build/
# (CDKF_PREFIX, default build) instead of the image; this is how the project's CI tests this file.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
DATA="$(cd "${1:-$ROOT/data/sample}" && pwd)"
BASELINE="${2:-$ROOT/docker/ci-example/baseline.json}"
REPORTS="${3:-$PWD/ci-reports}"
IMAGE="${CDKF_IMAGE:-cdkf-track:ci}"
mkdir -p "$REPORTS"
REPORTS="$(cd "$REPORTS" && pwd)"
BASELINE_DIR="$(cd "$(dirname "$BASELINE")" && pwd)"
BASELINE_FILE="$(basename "$BASELINE")"

if [ "${CDKF_CI_NO_DOCKER:-0}" = 1 ]; then
  export CDKF_PREFIX="${CDKF_PREFIX:-$ROOT/build}"
  run() { "$ROOT/docker/entrypoint.sh" "$@"; }
  D="$DATA" R="$REPORTS" B="$BASELINE_DIR"
else
  docker build -t "$IMAGE" -f "$ROOT/docker/Dockerfile" "$ROOT"
  run() {
    docker run --rm -v "$DATA:/data:ro" -v "$REPORTS:/reports" -v "$BASELINE_DIR:/baseline:ro" \
      "$IMAGE" "$@"
  }
  D=/data R=/reports B=/baseline
fi

# Every agent folder, the ego's first (agent 0: the pipeline's reference frame and the error
# model's ego), then the others in name order.
dets=()
[ -d "$DATA/detection/ego" ] && dets+=(--det "ego=$D/detection/ego")
for agent in "$DATA"/detection/*/; do
  name="$(basename "$agent")"
  [ "$name" = ego ] && continue
  dets+=(--det "$name=$D/detection/$name")
done

set +e
run evaluate "${dets[@]}" --labels "$D/label" --seqmap "$D/seqmap.txt" --out "$R" \
  --preset "${CDKF_PRESET:-cdkf}" --protocol 3d \
  --require 'samota>=50' --require 'mota>=40' \
  --baseline "$B/$BASELINE_FILE" --max-drop "${CDKF_MAX_DROP:-0.5}" \
  --junit "$R/junit.xml" --json "$R/gate.json"
status=$?
set -e
echo "ci.sh: gate exit code $status; reports in $REPORTS (junit.xml, gate.json, results/)"
exit $status
