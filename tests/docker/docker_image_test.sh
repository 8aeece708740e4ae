#!/usr/bin/env bash
# The image for real, where Docker can run (scripts/docker-env.sh starts an engine and makes the
# base images on a machine like the project's): it builds docker/Dockerfile, then checks with
# real containers
#   - the runtime image: its size, no compilers, the user cdkf (uid 1000), a cached rebuild that
#     does not compile again after a change under tests/;
#   - the server in one container with its database in a volume, a client in another beside it
#     (--network container:<server>, as the README says), the run in the volume;
#   - `docker stop` during a submission, the server started again, `submit --resume` finishing
#     the run; the HEALTHCHECK reporting healthy;
#   - `evaluate` passing and failing against a baseline, each with a valid JUnit file, and
#     docker/ci-example/ci.sh as github-actions.yml calls it.
# Usage: docker_image_test.sh SOURCE_DIR   (exit 77, skipped, where Docker cannot run)
set -euo pipefail
SRC="$(cd "$1" && pwd)"
cd "$SRC"
# shellcheck source=../../scripts/docker-env.sh
. scripts/docker-env.sh
if [ "${CDKF_SKIP_IMAGE_TEST:-0}" = 1 ]; then
  echo "SKIP: CDKF_SKIP_IMAGE_TEST=1" >&2
  exit 77
fi
set +e
docker_env_up
rc=$?
set -e
if [ "$rc" != 0 ]; then
  echo "SKIP: Docker cannot run here (see above); the image is not tested" >&2
  exit "$rc"
fi

TMP="$(mktemp -d)"
chmod 755 "$TMP"
ID="cdkf-test-$$"
IMAGE="cdkf-track:$ID"
SRV="$ID-server"
VOL="$ID-db"
PART="cdkf-image-$$"
PROBE="$SRC/tests/docker/.cache-probe-$$"
cleanup() {
  docker rm -f "$SRV" "$ID-client" > /dev/null 2>&1 || true
  docker volume rm -f "$VOL" > /dev/null 2>&1 || true
  docker image rm -f "$IMAGE" > /dev/null 2>&1 || true
  rm -f "$PROBE"
  rm -rf "$TMP"
  docker_env_down
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }

# ---- the build: cold (or whatever this machine's engine has cached), then cached ------------
t0="$(now)"
docker build --network host -t "$IMAGE" -f docker/Dockerfile . > "$TMP/build.log" 2>&1 \
  || fail "docker build failed: $(tail -n 30 "$TMP/build.log")"
echo "image build: $(since "$t0") s"
echo "probe" > "$PROBE"  # a new file under tests/: the compile stage must come from the cache
t0="$(now)"
docker build --network host -t "$IMAGE" -f docker/Dockerfile . > "$TMP/rebuild.log" 2>&1 \
  || fail "the second docker build failed: $(tail -n 30 "$TMP/rebuild.log")"
echo "cached rebuild after a change under tests/: $(since "$t0") s"
rm -f "$PROBE"
grep -A1 'RUN CDKF_JOBS' "$TMP/rebuild.log" | grep -q 'Using cache' \
  || fail "a change under tests/ rebuilt the compile stage: $(cat "$TMP/rebuild.log")"
size=$(docker image inspect -f '{{.Size}}' "$IMAGE")
echo "runtime image: $((size / 1000000)) MB"
[ "$size" -lt 300000000 ] || fail "the runtime image is $size bytes"
if docker run --rm --entrypoint sh "$IMAGE" -c 'command -v gcc || command -v g++ || command -v cc' \
   > /dev/null 2>&1; then
  fail "the runtime image has a compiler"
fi
[ "$(docker run --rm --entrypoint id "$IMAGE" -u)" = 1000 ] || fail "the image does not run as uid 1000"
docker run --rm "$IMAGE" help > "$TMP/help" || fail "entrypoint help"
grep -q "evaluate --det" "$TMP/help" || fail "entrypoint help: $(cat "$TMP/help")"

# ---- the server in a container, its database in a volume; clients beside it ----------------
docker volume create "$VOL" > /dev/null
start_server() {
  # CDKF_PARTITION: the server's partition, and the HEALTHCHECK client's.
  docker run -d --name "$SRV" -e CDKF_PARTITION="$PART" -v "$VOL:/var/lib/cdkf" "$IMAGE" server \
    > /dev/null
}
client() {  # a client container in the server's network namespace (loopback DDS)
  docker run --rm --network "container:$SRV" -v "$SRC/data/sample:/data:ro" \
    -v "$TMP/work:/work" "$IMAGE" "$@" --partition "$PART"
}
wait_up() {
  for _ in $(seq 1 60); do
    if client status --timeout 1000 > /dev/null 2>&1; then return 0; fi
    sleep 0.5
  done
  fail "the server container does not answer: $(docker logs "$SRV" 2>&1 | tail -n 20)"
}
mkdir -p "$TMP/work/cred"
chmod -R a+rwx "$TMP/work"  # the containers' user (uid 1000) writes there
start_server
wait_up
S=/data
sample=(--det ego=$S/detection/ego --det 1=$S/detection/1 --labels $S/label --seqmap $S/seqmap.txt)
client submit "${sample[@]}" --name in-docker --credentials /work/cred --json > "$TMP/submit.json" \
  || fail "submit from a client container failed"
python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["run"]["frames"] == 120, d' \
  "$TMP/submit.json" || fail "the submitted run: $(cat "$TMP/submit.json")"
client runs --json | grep -q '"name":"in-docker"' || fail "the run is not listed"
docker run --rm -v "$VOL:/v" --entrypoint ls "$IMAGE" /v | grep -qx cdkf.sqlite \
  || fail "the database is not in the volume"
# A client in a container of its own network cannot reach it (loopback DDS): said, not hung.
set +e
docker run --rm "$IMAGE" runs --partition "$PART" --timeout 1500 > /dev/null 2> "$TMP/alone.err"
rc=$?
set -e
[ "$rc" = 3 ] || fail "a client in its own network: expected exit 3, got $rc"

# ---- docker stop during a submission, then --resume on the server started again -----------
# Long enough (4,000 frames in batches of 2, one in flight) that the stop comes in the middle.
docker run --rm -v "$TMP/work:/work" "$IMAGE" simulate --out /work/sim --sequences 8 \
  --frames 500 > /dev/null || fail "simulate"
sim=(--det ego=/work/sim/detection/ego --det 1=/work/sim/detection/1 --labels /work/sim/label
     --seqmap /work/sim/seqmap.txt)
docker run -d --name "$ID-client" --network "container:$SRV" -v "$TMP/work:/work" "$IMAGE" \
  submit "${sim[@]}" --name stopped --batch 2 --window 1 --failover 0 --credentials /work/cred \
  --partition "$PART" > /dev/null
for _ in $(seq 1 100); do  # until some batches are in
  f=$(client runs --json 2>/dev/null | python3 -c '
import json, sys
runs = [r for r in json.load(sys.stdin)["runs"] if r["name"] == "stopped"]
print(runs[0]["frames"] if runs else 0)' 2>/dev/null || echo 0)
  [ "${f:-0}" -gt 0 ] && break
  sleep 0.2
done
t0="$(now)"
docker stop "$SRV" > /dev/null
echo "docker stop of the server during a submission: $(since "$t0") s"
set +e
docker wait "$ID-client" > "$TMP/client.rc"
set -e
docker logs "$ID-client" > "$TMP/client.log" 2>&1 || true
docker rm -f "$ID-client" > /dev/null
[ "$(cat "$TMP/client.rc")" != 0 ] \
  || fail "the interrupted submission claims success: $(tail -n 5 "$TMP/client.log")"
run=$(grep -oE 'submit --resume [0-9]+' "$TMP/client.log" | head -n1 | awk '{print $3}')
[ -n "$run" ] || fail "the interrupted submission does not say how to resume: $(cat "$TMP/client.log")"
docker start "$SRV" > /dev/null
wait_up
client submit "${sim[@]}" --resume "$run" --credentials /work/cred --json > "$TMP/resumed.json" \
  || fail "submit --resume $run failed"
python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["run"]["frames"] == 4000, d' \
  "$TMP/resumed.json" || fail "the resumed run: $(cat "$TMP/resumed.json")"
for _ in $(seq 1 90); do  # the HEALTHCHECK's first check comes after its interval (30 s)
  health=$(docker inspect -f '{{.State.Health.Status}}' "$SRV")
  [ "$health" = healthy ] && break
  sleep 1
done
[ "$health" = healthy ] || fail "the server container is '$health', not healthy"
t0="$(now)"
docker stop "$SRV" > /dev/null
echo "docker stop of an idle server: $(since "$t0") s"
[ "$(docker inspect -f '{{.State.ExitCode}}' "$SRV")" = 0 ] || fail "the server did not exit 0"

# ---- evaluate in a container: pass and fail against a baseline, with JUnit files ----------
mkdir -p "$TMP/rep" && chmod a+rwx "$TMP/rep"
python3 - "$SRC/docker/ci-example/baseline.json" "$TMP/rep/better.json" <<'PY'
import json, sys
b = json.load(open(sys.argv[1]))
b["metrics"]["samota"] += 5
json.dump(b, open(sys.argv[2], "w"))
PY
evaluate() {
  docker run --rm -v "$SRC/data/sample:/data:ro" -v "$TMP/rep:/reports" \
    -v "$SRC/docker/ci-example:/baseline:ro" "$IMAGE" evaluate "${sample[@]}" --protocol 3d \
    --require 'samota>=50' --junit "/reports/$1.xml" --out "/reports/$1" "${@:2}"
}
evaluate pass --baseline /baseline/baseline.json > /dev/null || fail "evaluate against the baseline"
set +e
evaluate fail --baseline /reports/better.json > /dev/null 2>&1
rc=$?
set -e
[ "$rc" = 1 ] || fail "evaluate against a better baseline: expected exit 1, got $rc"
for f in pass fail; do
  python3 -c 'import sys, xml.dom.minidom; xml.dom.minidom.parse(sys.argv[1])' "$TMP/rep/$f.xml" \
    || fail "$f.xml is not XML"
done
grep -q '<failure' "$TMP/rep/fail.xml" || fail "the failing gate's JUnit has no failure"
grep -q '<failure' "$TMP/rep/pass.xml" && fail "the passing gate's JUnit has a failure"

# ---- docker/ci-example/ci.sh as github-actions.yml calls it ---------------------------------
(cd "$TMP" && CDKF_IMAGE="$IMAGE" CDKF_DOCKER_BUILD_ARGS="--network host" \
  "$SRC/docker/ci-example/ci.sh" "$SRC/data/sample" "$SRC/docker/ci-example/baseline.json" \
  ci-reports > ci.out 2>&1) || fail "ci.sh failed: $(tail -n 20 "$TMP/ci.out")"
for f in junit.xml gate.json results/0000.txt; do
  [ -s "$TMP/ci-reports/$f" ] || fail "ci.sh did not write $f"
done
echo "docker image: ok"
