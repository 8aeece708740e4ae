#!/usr/bin/env bash
# The Docker image's steps without Docker (which cannot run on the project's build machines):
# the Dockerfile's static check, the runtime package set, `cmake --install` into a prefix laid out
# like the image's /opt/cdkf, the entrypoint's commands from that prefix (server, client, an
# evaluation with the gate), and the CI example's shell job on the committed sample, passing and
# failing. Usage: docker_scripts_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
SRC="$1"
BUILD="$2"
TMP="$(mktemp -d)"
SERVER=""
cleanup() {
  if [ -n "$SERVER" ]; then kill -TERM "$SERVER" 2>/dev/null || true; wait "$SERVER" 2>/dev/null || true; fi
  rm -rf "$TMP"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
cd "$SRC"

./scripts/check-docker.sh
./scripts/install-deps.sh runtime

cmake --install "$BUILD" --prefix "$TMP/opt" > /dev/null
for f in bin/cdkf bin/cdkf-server share/cdkf/cyclonedds-loopback.xml share/cdkf/models/learned_kf.bin \
         share/cdkf/models/error_model.json share/cdkf/configs/presets/cdkf.json \
         share/cdkf/configs/tracker-only-learned.json; do
  [ -e "$TMP/opt/$f" ] || fail "cmake --install did not install $f"
done
export CDKF_PREFIX="$TMP/opt"
EP=docker/entrypoint.sh

"$EP" help | grep -q "server \[cdkf-server options\]" || fail "entrypoint help"
set +e
"$EP" no-such-command 2> "$TMP/err"; rc=$?
set -e
[ "$rc" = 2 ] || fail "an unknown command must exit 2, got $rc"

# The server from the prefix, with the loopback configuration the entrypoint points Cyclone at.
PART="cdkf-docker-test-$$"
CDKF_DB="$TMP/db/cdkf.sqlite" "$EP" server --partition "$PART" 2> "$TMP/server.log" &
SERVER=$!
up=0
for _ in $(seq 1 60); do
  if "$EP" status --partition "$PART" --timeout 500 > /dev/null 2>&1; then up=1; break; fi
done
[ "$up" = 1 ] || fail "the server started by the entrypoint does not answer: $(cat "$TMP/server.log")"
S=data/sample
"$EP" submit --partition "$PART" --det ego=$S/detection/ego --det 1=$S/detection/1 --labels $S/label \
  --seqmap $S/seqmap.txt --name docker-test > /dev/null
"$EP" runs --partition "$PART" --json | grep -q '"name":"docker-test"' || fail "the run is not listed"
kill -TERM "$SERVER"; wait "$SERVER"; SERVER=""
[ -f "$TMP/db/cdkf.sqlite" ] || fail "the server did not use CDKF_DB"

# The CI example, passing against the committed baseline, then failing against a better one.
CDKF_CI_NO_DOCKER=1 docker/ci-example/ci.sh "$S" docker/ci-example/baseline.json "$TMP/reports" \
  > "$TMP/ci.out" 2>&1 || fail "ci.sh failed on the committed sample: $(cat "$TMP/ci.out")"
for f in junit.xml gate.json results/0000.txt; do
  [ -s "$TMP/reports/$f" ] || fail "ci.sh did not write $f"
done
grep -q '<testsuite' "$TMP/reports/junit.xml" || fail "junit.xml has no testsuite"
python3 - "$SRC/docker/ci-example/baseline.json" "$TMP/better.json" <<'PY'
import json, sys
b = json.load(open(sys.argv[1]))
b["metrics"]["samota"] += 5  # a baseline 5 points better than what the tracker gives
json.dump(b, open(sys.argv[2], "w"))
PY
set +e
CDKF_CI_NO_DOCKER=1 docker/ci-example/ci.sh "$S" "$TMP/better.json" "$TMP/reports2" > "$TMP/ci2.out" 2>&1
rc=$?
set -e
[ "$rc" = 1 ] || fail "a 5-point drop against the baseline must fail the gate with 1, got $rc: $(cat "$TMP/ci2.out")"
grep -q '<failure' "$TMP/reports2/junit.xml" || fail "the failing gate's junit.xml has no failure"
echo "docker scripts: ok"
