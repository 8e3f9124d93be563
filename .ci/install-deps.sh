#!/usr/bin/env bash
# Installs every Debian 12 package tsobs needs: build tools, libraries, plotting and the
# reference SDP solvers used by the tests and the benchmark. Idempotent: packages already
# present are skipped by apt-get, and `apt-get update` only runs when something is missing.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config ninja-build
  libeigen3-dev coinor-libipopt-dev libnlopt-cxx-dev libsuitesparse-dev
  catch2 nlohmann-json3-dev libcli11-dev
  libginac-dev libmpfi-dev
  gnuplot-nox jq
  sdpa dsdp coinor-csdp
  clang libclang-rt-14-dev
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
