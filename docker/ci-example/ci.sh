#!/usr/bin/env bash
# A CI job in plain shell: build the CDKF-Track image, run the tracker on a mounted data set,
# gate the result against thresholds and a stored baseline, and keep the reports as artefacts.
#
#   docker/ci-example/ci.sh [DATA_DIR] [BASELINE_JSON] [REPORT_DIR]
#
# DATA_DIR is a data set in the V2V4Real layout (detection/<agent>/, label/, seqmap.txt;
# default: the committed synthetic sample); REPORT_DIR defaults to ./ci-reports (ignored by git
# and by the image's build context). The exit code is the gate's: 0 pass, 1 a gate failed, 2 bad
# input (a missing folder or baseline) or a failed image build.
#
# Environment: CDKF_IMAGE (tag, default cdkf-track:ci); CDKF_JOBS (compile jobs; default the
# runner's cores, as the Dockerfile's); CDKF_CACHE_FROM (an image to reuse layers of, e.g. the last main build pushed
# to a registry: pulled if it can be); CDKF_DOCKER_BUILD_ARGS (more `docker build` arguments, e.g.
# --network host); CDKF_PRESET, CDKF_MAX_DROP. With CDKF_CI_NO_DOCKER=1 the same entrypoint runs
# from a checkout's build/ (CDKF_PREFIX, default build) instead of the image.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
bad() { echo "ci.sh: $*" >&2; exit 2; }
DATA_ARG="${1:-$ROOT/data/sample}"
[ -d "$DATA_ARG" ] || bad "data folder $DATA_ARG does not exist"
DATA="$(cd "$DATA_ARG" && pwd)"
BASELINE="${2:-$ROOT/docker/ci-example/baseline.json}"
[ -f "$BASELINE" ] || bad "baseline $BASELINE does not exist"
REPORTS="${3:-$PWD/ci-reports}"
IMAGE="${CDKF_IMAGE:-cdkf-track:ci}"
for part in detection label seqmap.txt; do
  [ -e "$DATA/$part" ] || bad "$DATA has no $part (expected the V2V4Real layout)"
done
mkdir -p "$REPORTS"
REPORTS="$(cd "$REPORTS" && pwd)"
BASELINE_DIR="$(cd "$(dirname "$BASELINE")" && pwd)"
BASELINE_FILE="$(basename "$BASELINE")"

if [ "${CDKF_CI_NO_DOCKER:-0}" = 1 ]; then
  export CDKF_PREFIX="${CDKF_PREFIX:-$ROOT/build}"
  run() { "$ROOT/docker/entrypoint.sh" "$@"; }
  D="$DATA" R="$REPORTS" B="$BASELINE_DIR"
else
  cache=()
  if [ -n "${CDKF_CACHE_FROM:-}" ]; then
    docker pull "$CDKF_CACHE_FROM" > /dev/null 2>&1 || echo "ci.sh: no $CDKF_CACHE_FROM to reuse" >&2
    cache=(--cache-from "$CDKF_CACHE_FROM")
  fi
  # shellcheck disable=SC2086  # CDKF_DOCKER_BUILD_ARGS is a list of arguments
  # The compile uses the builder's cores unless CDKF_JOBS says otherwise (an argument that
  # changes would make the compile stage miss the build cache).
  docker build -t "$IMAGE" -f "$ROOT/docker/Dockerfile" "${cache[@]}" \
    ${CDKF_JOBS:+--build-arg CDKF_JOBS="$CDKF_JOBS"} ${CDKF_DOCKER_BUILD_ARGS:-} "$ROOT" \
    || bad "the image did not build"
  # The container runs as the image's user (uid 1000); the reports folder must take its files.
  chmod a+rwx "$REPORTS"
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
  [ -d "$agent" ] || continue
  name="$(basename "$agent")"
  [ "$name" = ego ] && continue
  dets+=(--det "$name=$D/detection/$name")
done
[ "${#dets[@]}" -gt 0 ] || bad "$DATA/detection has no agent folder"

set +e
run evaluate "${dets[@]}" --labels "$D/label" --seqmap "$D/seqmap.txt" --out "$R" \
  --preset "${CDKF_PRESET:-cdkf}" --protocol 3d \
  --require 'samota>=50' --require 'mota>=40' \
  --baseline "$B/$BASELINE_FILE" --max-drop "${CDKF_MAX_DROP:-0.5}" \
  --junit "$R/junit.xml" --json "$R/gate.json"
status=$?
set -e
if [ "$status" -le 1 ]; then
  echo "ci.sh: gate exit code $status; reports in $REPORTS (junit.xml, gate.json, results/)"
else
  echo "ci.sh: exit code $status: bad input, no reports" >&2
fi
exit $status
