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

"$EP" help > "$TMP/help"
grep -q "server \[cdkf-server options\]" "$TMP/help" || fail "entrypoint help"
grep -qE 'set -euo|PREFIX=|^ *(case|esac|fi)\b' "$TMP/help" && fail "help prints shell code: $(cat "$TMP/help")"
set +e
"$EP" no-such-command > "$TMP/out" 2> "$TMP/err"; rc=$?
set -e
[ "$rc" = 2 ] || fail "an unknown command must exit 2, got $rc"
grep -q "unknown command 'no-such-command'" "$TMP/err" || fail "unknown command message: $(cat "$TMP/err")"
grep -qE 'set -euo|PREFIX=' "$TMP/err" && fail "the unknown-command message prints shell code"

# evaluate: bad options exit 2 before anything runs, naming the option; a missing baseline is
# found before the tracking (no results folder is made).
S=data/sample
ev=(--det ego=$S/detection/ego --labels $S/label --seqmap $S/seqmap.txt)
expect2() {  # expect2 WHAT PATTERN ARGS...: exit 2 with PATTERN on stderr
  local what="$1" pattern="$2"; shift 2
  set +e
  "$EP" "$@" > "$TMP/out" 2> "$TMP/err"; local rc=$?
  set -e
  [ "$rc" = 2 ] || fail "$what: expected exit 2, got $rc: $(cat "$TMP/err")"
  grep -q -- "$pattern" "$TMP/err" || fail "$what: expected '$pattern' in: $(cat "$TMP/err")"
}
expect2 "an unknown evaluate option" "unknown option '--bogus'" \
  evaluate "${ev[@]}" --out "$TMP/e1" --bogus 1 --require 'samota>=1'
expect2 "an option without its value" "--require needs a value" \
  evaluate "${ev[@]}" --out "$TMP/e2" --require
expect2 "a missing baseline" "baseline" \
  evaluate "${ev[@]}" --out "$TMP/e3" --baseline "$TMP/no-such-baseline.json"
[ -e "$TMP/e3/results" ] && fail "a missing baseline was found only after tracking"
expect2 "a bad requirement" "requirement" \
  evaluate "${ev[@]}" --out "$TMP/e4" --require 'samota>>1'
# --mode is the tracker's: it goes to cdkf track, not to the gate.
"$EP" evaluate "${ev[@]}" --out "$TMP/e5" --mode aggregate --require 'samota>=1' > /dev/null \
  || fail "evaluate --mode aggregate failed"
[ -s "$TMP/e5/results/0000.txt" ] || fail "evaluate --mode wrote no results"

# The server from the prefix, with the loopback configuration the entrypoint points Cyclone at.
PART="cdkf-docker-test-$$"
CDKF_DB="$TMP/db/cdkf.sqlite" "$EP" server --partition "$PART" 2> "$TMP/server.log" &
SERVER=$!
up=0
for _ in $(seq 1 60); do
  if "$EP" status --partition "$PART" --timeout 500 > /dev/null 2>&1; then up=1; break; fi
done
[ "$up" = 1 ] || fail "the server started by the entrypoint does not answer: $(cat "$TMP/server.log")"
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
# ci.sh's bad input exits 2 (1 means a gate failed), and says so.
for bad in "$TMP/no-such-data" "$TMP/empty"; do
  mkdir -p "$TMP/empty"
  set +e
  CDKF_CI_NO_DOCKER=1 docker/ci-example/ci.sh "$bad" docker/ci-example/baseline.json "$TMP/r3" \
    > "$TMP/ci3.out" 2>&1
  rc=$?
  set -e
  [ "$rc" = 2 ] || fail "ci.sh $bad must exit 2, got $rc: $(cat "$TMP/ci3.out")"
  grep -q "reports in" "$TMP/ci3.out" && fail "ci.sh $bad claims reports: $(cat "$TMP/ci3.out")"
done
mkdir -p "$TMP/nodet/label" && cp $S/seqmap.txt "$TMP/nodet/" && mkdir -p "$TMP/nodet/detection"
set +e
CDKF_CI_NO_DOCKER=1 docker/ci-example/ci.sh "$TMP/nodet" docker/ci-example/baseline.json "$TMP/r4" \
  > "$TMP/ci4.out" 2>&1
rc=$?
CDKF_CI_NO_DOCKER=1 docker/ci-example/ci.sh "$S" "$TMP/no-such-baseline.json" "$TMP/r5" \
  > "$TMP/ci5.out" 2>&1
rc5=$?
set -e
[ "$rc" = 2 ] || fail "ci.sh without agent folders must exit 2, got $rc: $(cat "$TMP/ci4.out")"
grep -q "has no agent folder" "$TMP/ci4.out" || fail "ci.sh without agents: $(cat "$TMP/ci4.out")"
[ "$rc5" = 2 ] || fail "ci.sh with a missing baseline must exit 2, got $rc5"
grep -qx "ci-reports/" .gitignore || fail ".gitignore does not ignore ci-reports/"
grep -q "checks: write" docker/ci-example/github-actions.yml || fail "github-actions.yml cannot publish checks"
echo "docker scripts: ok"
