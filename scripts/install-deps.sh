#!/usr/bin/env bash
# Installs the Debian packages that running, building and testing CDKF-Track need.
# Usage: scripts/install-deps.sh [runtime|build|all]   (default all, or $CDKF_DEPS)
# Idempotent: packages already present are skipped; `apt-get update` runs first
# only when something is missing.
set -euo pipefail

# What to install: runtime (the libraries the two programs load; the Docker image's runtime
# stage), build (compilers and -dev packages; its build stage), all (build + what the tests,
# benchmarks and fuzzing need; the default, used by the README commands and CI).
MODE="${1:-${CDKF_DEPS:-all}}"
case "$MODE" in
  runtime|build|all) ;;
  *) echo "install-deps: unknown mode '$MODE' (runtime, build or all)" >&2; exit 2 ;;
esac

packages=()
if [ "$MODE" = runtime ]; then
  packages+=(libddsc0debian libsqlite3-0 libssl3 libpq5 zlib1g)
else
  packages+=(
    build-essential cmake pkg-config
    libeigen3-dev
    libcli11-dev
    nlohmann-json3-dev
    libsqlite3-dev
    libssl-dev  # SHA-256 of the run credentials the server stores (server/src/credential.cpp)
    libpq-dev   # the PostgreSQL run store (cdkf-server --store postgresql://...)
    zlib1g-dev  # deflate of the stored inputs and tracks (storage/src/compact_bytes.cpp)
    cyclonedds-dev cyclonedds-tools
  )
  # libtorch builds the optional trainer (cdkf-train) and its tests; CDKF_NO_TORCH=1 skips it.
  if [ "${CDKF_NO_TORCH:-0}" != 1 ]; then
    packages+=(libtorch-dev libopenblas0-pthread)
  fi
fi
if [ "$MODE" = all ]; then
  packages+=(
    libgtest-dev libgmock-dev googletest
    ninja-build  # scripts/fuzz.sh's build of the fuzz targets (the main build uses make)
    libbenchmark-dev
    openssl    # the DDS Security test's certificates (scripts/gen-dds-security.sh)
    postgresql # a private PostgreSQL server for the PostgreSQL store's tests (initdb, pg_ctl)
    chromium fonts-dejavu-core  # cdkf report's pages rendered and measured (tests/client/report_browser_test.cpp)
    python3-jsonschema  # every command's --json checked against schema/json/ (json_schema_test)
    clang-format  # CI checks that every C++ file is formatted (scripts/check-format.sh)
    # The Python package cdkf (python/): pybind11 and Debian's interpreter, numpy; pytest runs
    # its tests, matplotlib its example.
    pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib
    docker.io debootstrap  # the image built and run for real (tests/docker/docker_image_test.sh)
  )
  # clang with libFuzzer, ASan and UBSan builds the fuzz targets (scripts/fuzz.sh); CDKF_NO_FUZZ=1
  # skips it.
  if [ "${CDKF_NO_FUZZ:-0}" != 1 ]; then
    packages+=(clang libclang-rt-14-dev)
  fi
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps ($MODE): all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
