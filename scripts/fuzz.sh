#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang (ASan + UBSan) into build-fuzz/ and runs each
# for SECONDS_PER_TARGET seconds (default 60), then prints a table of runs, speed, coverage and
# crashes. Exits 1 if any target crashed (the crash input's path is printed; copy it to
# fuzz/regressions/<target>/ once the bug is fixed), 2 on a build or usage error.
#
# Usage: scripts/fuzz.sh [SECONDS_PER_TARGET]
# Environment:
#   CDKF_FUZZ_BUILD_DIR  build folder (default build-fuzz)
#   CDKF_FUZZ_TARGETS    space-separated subset of the targets (default: all of fuzz/*_fuzz.cpp)
#   CDKF_FUZZ_PARALLEL   targets fuzzed at the same time (default 1; each uses one core)
#   CDKF_JOBS            build jobs (default 2)
#
# The seed corpus fuzz/corpus/<target>/ and the regression inputs fuzz/regressions/<target>/ are
# copied into BUILD/corpus/<target>/, which keeps what the fuzzer adds between runs; the
# repository is not written. Crash inputs go to BUILD/artifacts/<target>/, logs to BUILD/logs/.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds="${1:-60}"
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "usage: scripts/fuzz.sh [SECONDS_PER_TARGET]" >&2
  exit 2
fi
build="${CDKF_FUZZ_BUILD_DIR:-build-fuzz}"
parallel="${CDKF_FUZZ_PARALLEL:-1}"

# clang and its runtime libraries (libFuzzer, ASan, UBSan) are in scripts/install-deps.sh's list.
./scripts/install-deps.sh all

start=$(date +%s)
mkdir -p "$build/logs"
if ! cmake -S . -B "$build" -G Ninja -DCDKF_FUZZ=ON -DCMAKE_C_COMPILER=clang \
  -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCDKF_BUILD_TESTS=OFF \
  -DCDKF_BUILD_BENCHMARKS=OFF >"$build/logs/configure.log" 2>&1; then
  cat "$build/logs/configure.log" >&2
  echo "fuzz.sh: configure failed" >&2
  exit 2
fi
if ! cmake --build "$build" -j"${CDKF_JOBS:-2}" --target cdkf_fuzzers; then
  echo "fuzz.sh: build failed" >&2
  exit 2
fi
built=$(date +%s)

if [ -n "${CDKF_FUZZ_TARGETS:-}" ]; then
  read -r -a targets <<<"$CDKF_FUZZ_TARGETS"
else
  targets=()
  for f in fuzz/*_fuzz.cpp; do
    t="$(basename "$f" _fuzz.cpp)"
    if [ -x "$build/bin/cdkf_fuzz_$t" ]; then targets+=("$t"); fi
  done
fi

dict_of() {
  case "$1" in
    config) echo fuzz/dict/config.dict ;;
    text_fields | seqmap | detections | tracking_file | dataset_stats) echo fuzz/dict/kitti.dict ;;
  esac
}

run_one() {
  local t="$1" corpus="$build/corpus/$1" art="$build/artifacts/$1/" dict
  mkdir -p "$corpus" "$art"
  cp -n fuzz/corpus/"$t"/* "$corpus"/ 2>/dev/null || true
  if [ -d "fuzz/regressions/$t" ]; then cp -n fuzz/regressions/"$t"/* "$corpus"/ 2>/dev/null || true; fi
  rm -f "$corpus"/README*
  local args=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
              -artifact_prefix="$art")
  dict="$(dict_of "$t")"
  if [ -n "$dict" ]; then args+=(-dict="$dict"); fi
  local rc=0
  "$build/bin/cdkf_fuzz_$t" "${args[@]}" "$corpus" >"$build/logs/$t.log" 2>&1 || rc=$?
  echo "$rc" >"$build/logs/$t.rc"
}

echo "fuzz.sh: ${#targets[@]} targets, ${seconds} s each, ${parallel} at a time"
for t in "${targets[@]}"; do
  rm -f "$build/logs/$t.rc"
  while [ "$(jobs -rp | wc -l)" -ge "$parallel" ]; do wait -n || true; done
  run_one "$t" &
done
wait

# The table: runs, exec/s, coverage (edges / features at the end), corpus, crash.
stat() { sed -n "s/^stat::$1: *//p" "$2" | tail -n 1; }
crashed=0
printf '\n%-14s %10s %8s %7s %8s %12s  %s\n' target runs exec/s cov ft corpus result
for t in "${targets[@]}"; do
  log="$build/logs/$t.log"
  rc="$(cat "$build/logs/$t.rc" 2>/dev/null || echo 99)"
  runs="$(stat number_of_executed_units "$log")"
  speed="$(stat average_exec_per_sec "$log")"
  last="$(grep -E '^#[0-9]+.*cov: ' "$log" | tail -n 1 || true)"
  cov="$(sed -n 's/.*cov: \([0-9]*\).*/\1/p' <<<"$last")"
  ft="$(sed -n 's/.*ft: \([0-9]*\).*/\1/p' <<<"$last")"
  corp="$(sed -n 's/.*corp: \([0-9]*\/[0-9]*[a-zA-Z]*\).*/\1/p' <<<"$last")"
  result=ok
  if [ "$rc" != 0 ]; then
    crashed=1
    artifact="$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$log" | tail -n 1)"
    result="CRASH rc=$rc ${artifact:-(no input saved; see $log)}"
  fi
  printf '%-14s %10s %8s %7s %8s %12s  %s\n' "$t" "${runs:--}" "${speed:--}" "${cov:--}" \
    "${ft:--}" "${corp:--}" "$result"
done
end=$(date +%s)
echo "fuzz.sh: build $((built - start)) s, fuzzing $((end - built)) s; logs in $build/logs/"
if [ "$crashed" != 0 ]; then
  echo "fuzz.sh: a target crashed; the report is at the end of its log:" >&2
  for t in "${targets[@]}"; do
    if [ "$(cat "$build/logs/$t.rc" 2>/dev/null || echo 99)" != 0 ]; then
      echo "---- $t ($build/logs/$t.log)" >&2
      grep -E 'ERROR|SUMMARY|property violated|runtime error|Test unit written' "$build/logs/$t.log" \
        | head -n 20 >&2 || true
    fi
  done
  exit 1
fi
