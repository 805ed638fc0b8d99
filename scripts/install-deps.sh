#!/usr/bin/env bash
# Installs the Debian 12 packages cagemark builds with.
# Safe to run again: apt-get skips what is there. Needs root (or sudo). Usage: [--fuzz] [--lint]
set -euo pipefail
PKGS=(cmake ninja-build g++ pkg-config
      libeigen3-dev libspectra-dev libosd-dev libopenmesh-dev libcgal-dev libnanoflann-dev
      libtinygltf-dev libdraco-dev draco libmeshoptimizer-dev libstb-dev liblz4-dev nlohmann-json3-dev libcli11-dev
      libssl-dev libcurl4-openssl-dev openssl
      libtbb-dev libsqlite3-dev libsimdjson-dev libgtest-dev libgmock-dev libbenchmark-dev
      chromium)  # chromium: tests/test_report.cpp opens the bulk HTML report headless (no network)
# --fuzz: also clang, its libFuzzer/sanitizer runtimes and lld, for the sanitizer build and fuzz/
# (scripts/fuzz.sh, CI); optional for everything else.
# --lint: clang-format and clang-tidy (scripts/format.sh, scripts/tidy.sh; CI).
# --blender: Blender 3.4.1 and numpy, for the Blender round trips of scripts/independent_tools.sh
# (skipped without it). Not in CI's install: ~110 packages, 79 MB to download, ~2.5 min here.
for a in "$@"; do
  case $a in
    --fuzz) PKGS+=(clang libclang-rt-14-dev lld) ;;
    --lint) PKGS+=(clang-format clang-tidy) ;;
    --blender) PKGS+=(blender python3-numpy) ;;
    *) echo "install-deps: unknown option $a (--fuzz, --lint, --blender)" >&2; exit 2 ;;
  esac
done
# Test-only tools: node/npm (glTF-Transform, gltfpack, the Khronos validator, installed by the
# test scripts into the build tree) and python3 (tests/independent_subdiv.py). Debian's are taken
# only where the machine has none of its own.
command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1 || PKGS+=(nodejs npm)
command -v python3 >/dev/null 2>&1 || PKGS+=(python3)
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
