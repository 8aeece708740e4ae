#!/usr/bin/env bash
# Installs the Debian packages (idempotent; CDKF_DEPS=build|all, default all), then configures
# and builds everything into build/ (CDKF_BUILD_DIR) with CDKF_JOBS jobs (default: the cores).
# Usage: scripts/build.sh [extra cmake arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh "${CDKF_DEPS:-all}"
BUILD_DIR="${CDKF_BUILD_DIR:-build}"
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build "$BUILD_DIR" -j"${CDKF_JOBS:-$(nproc)}"
