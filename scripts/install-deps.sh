#!/usr/bin/env bash
# Installs the Debian 12 packages cagemark builds with (see ../shared/notes/debian-dependencies.md).
# Safe to run again: apt-get skips what is there. Needs root (or sudo). Usage: [--fuzz]
set -euo pipefail
PKGS=(cmake ninja-build g++ pkg-config
      libeigen3-dev libspectra-dev libosd-dev libopenmesh-dev libcgal-dev libnanoflann-dev
      libtinygltf-dev libdraco-dev draco libstb-dev nlohmann-json3-dev libcli11-dev libssl-dev
      libtbb-dev libsqlite3-dev libgtest-dev libgmock-dev libbenchmark-dev
      chromium)  # chromium: tests/test_report.cpp opens the bulk HTML report headless (no network)
# --fuzz: also clang and its libFuzzer/sanitizer runtimes, for the sanitizer build and fuzz/
# (scripts/fuzz.sh, CI); optional for everything else.
if [ "${1:-}" = "--fuzz" ]; then PKGS+=(clang libclang-rt-14-dev); fi
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PKGS[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
