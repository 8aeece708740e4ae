#!/usr/bin/env bash
# Static checks of docker/Dockerfile (Docker cannot run on the project's build machines): every
# path it COPYs exists in the repository, every script it runs exists and is executable, every
# folder the top-level CMakeLists.txt adds is copied into the build stage, the runtime stage
# gets the entrypoint, and .dockerignore keeps build outputs out of the context.
# Usage: scripts/check-docker.sh   (exit 1 with one line per problem)
set -euo pipefail
cd "$(dirname "$0")/.."
DF=docker/Dockerfile
fail=0
problem() { echo "check-docker: $DF: $*" >&2; fail=1; }

[ -f "$DF" ] || { echo "check-docker: $DF is missing" >&2; exit 1; }
grep -q '^FROM debian:bookworm AS build' "$DF" || problem "the build stage must be FROM debian:bookworm AS build"
grep -q '^FROM debian:bookworm-slim AS runtime' "$DF" || problem "the runtime stage must be FROM debian:bookworm-slim AS runtime"

# COPY sources (not --from=stage copies) must exist.
while read -r src; do
  [ -e "$src" ] || problem "COPY source '$src' does not exist"
done < <(grep -E '^COPY ' "$DF" | grep -v -- '--from=' | awk '{for (i = 2; i < NF; ++i) print $i}')

# Scripts run by RUN lines must exist and be executable.
while read -r script; do
  path="${script#./}"
  path="${path#/tmp/}"
  [ -f "$path" ] || [ -f "scripts/$(basename "$path")" ] || problem "RUN calls '$script', which does not exist"
  f="$path"; [ -f "$f" ] || f="scripts/$(basename "$path")"
  [ -x "$f" ] || problem "RUN calls '$script', which is not executable"
done < <(grep -E '^(RUN|    |  ).*\.sh' "$DF" | grep -oE '(\./|/tmp/)[A-Za-z0-9_./-]+\.sh' | sort -u)

# Every add_subdirectory() of the top-level CMakeLists.txt that an image's build (tests and
# benchmarks off) needs is copied into the build stage; the test-only folders, the data and the
# scripts other than the two the build runs are not, so that changing them does not rebuild the
# compile stage.
test_only=" tests benchmarks support fuzz "
while read -r dir; do
  if [[ "$test_only" == *" $dir "* ]]; then
    grep -qE "^COPY $dir( |/)" "$DF" && problem "the build stage COPYs '$dir', which only the tests need"
  else
    grep -qE "^COPY $dir( |/)" "$DF" || problem "the build stage does not COPY '$dir' (added by CMakeLists.txt)"
  fi
done < <(grep -oE '^ *add_subdirectory\(([a-z_]+)' CMakeLists.txt | sed -E 's/.*\(//')
grep -qE '^COPY (data|docs|\.)[ /]' "$DF" && problem "the build stage COPYs data, docs or the whole context"
grep -qE '^COPY scripts +scripts' "$DF" && problem "the build stage COPYs all of scripts/ (only build.sh and install-deps.sh)"
grep -q -- '--strip' "$DF" || problem "the binaries are installed without --strip"
grep -q '^USER ' "$DF" || problem "the image runs as root (no USER)"
grep -q '^HEALTHCHECK ' "$DF" || problem "no HEALTHCHECK"
grep -q '^ENV.*DEBIAN_FRONTEND' "$DF" && problem "DEBIAN_FRONTEND is set with ENV (it stays in the image; use ARG)"

# The entrypoint exists, is executable, and is installed.
[ -x docker/entrypoint.sh ] || problem "docker/entrypoint.sh is missing or not executable"
grep -q 'docker/entrypoint.sh' "$DF" || problem "the entrypoint is not copied into the image"
grep -q '^ENTRYPOINT ' "$DF" || problem "no ENTRYPOINT"
# The CI example's script and baseline exist.
[ -x docker/ci-example/ci.sh ] || problem "docker/ci-example/ci.sh is missing or not executable"
[ -f docker/ci-example/baseline.json ] || problem "docker/ci-example/baseline.json is missing"
# Build outputs stay out of the context.
for p in build/ 'build-\*/' out/ ci-reports/; do
  grep -qx "$p" .dockerignore || problem ".dockerignore does not exclude $p"
done
if [ "$fail" = 0 ]; then echo "check-docker: $DF ok"; fi
exit $fail
