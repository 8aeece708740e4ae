#!/usr/bin/env bash
# Installs the Debian packages that building and testing CDKF-Track need.
# Idempotent: packages already present are skipped; `apt-get update` runs first
# only when something is missing.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev
  libcli11-dev
  nlohmann-json3-dev
  libsqlite3-dev
  cyclonedds-dev cyclonedds-tools
  libgtest-dev libgmock-dev googletest
  libbenchmark-dev
)
# libtorch builds the optional trainer (cdkf-train) and its tests; CDKF_NO_TORCH=1 skips it.
if [ "${CDKF_NO_TORCH:-0}" != 1 ]; then
  packages+=(libtorch-dev libopenblas0-pthread)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
