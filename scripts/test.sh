#!/usr/bin/env bash
# Quick start, command 2: install the Debian packages, build (Release, ./build), run the whole
# test suite — every test, `quick` and `full` labels (ctest -L quick alone is the developer loop).
# CAGEMARK_CMAKE_ARGS: extra arguments for cmake (CI passes -DCAGEMARK_WERROR=ON).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
# shellcheck disable=SC2086
scripts/build.sh ${CAGEMARK_CMAKE_ARGS:-}
ctest --test-dir build --output-on-failure -j"$(nproc)"
