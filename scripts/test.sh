#!/usr/bin/env bash
# Builds everything and runs the whole test suite with ctest.
#
# Real-data tests (V2V4Real, the AB3DMOT conformance fixture) run when CDKF_DATA and
# CDKF_REFERENCE point at the shared data and reference folders; without them those tests skip
# with a message and everything else still runs. If a ../shared folder sits beside the checkout,
# it is used by default.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${CDKF_DATA:-}" ] && [ -d ../shared/data ]; then export CDKF_DATA="$(cd ../shared/data && pwd)"; fi
if [ -z "${CDKF_REFERENCE:-}" ] && [ -d ../shared/reference ]; then
  export CDKF_REFERENCE="$(cd ../shared/reference && pwd)"
fi
echo "test.sh: CDKF_DATA=${CDKF_DATA:-<unset: real-data tests skip>}"
echo "test.sh: CDKF_REFERENCE=${CDKF_REFERENCE:-<unset: conformance tests skip>}"
./scripts/build.sh
cd "${CDKF_BUILD_DIR:-build}"
# Screenshots of cdkf report's default pages (tests/client/report_browser_test.cpp), kept by CI.
export CDKF_ARTIFACT_DIR="${CDKF_ARTIFACT_DIR:-$PWD/artifacts}"
ctest --output-on-failure -j2 "$@"
# CI also fuzzes every input surface briefly (clang + libFuzzer, ASan, UBSan; fuzz/README.md);
# CDKF_FUZZ_SECONDS sets the time per target.
if [ "${CI:-}" = true ]; then
  cd - > /dev/null
  ./scripts/fuzz.sh "${CDKF_FUZZ_SECONDS:-30}"
fi
