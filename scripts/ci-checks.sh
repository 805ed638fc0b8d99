#!/usr/bin/env bash
# CI stage 2, run by .ci/run after scripts/test.sh (which built ./build): the habits and the
# library's packaging.
#  1. clang-format: every C++ file as .clang-format writes it (scripts/format.sh --check);
#  2. clang-tidy: .clang-tidy's checks on the C++ sources the last commit changed
#     (scripts/tidy.sh; TIDY_BASE=v0.1.0 checks every file changed since that tag);
#  3. `cmake --install` into a temporary prefix, then examples/consumer configured with
#     find_package(cagemark), built and run against the installed tree only.
set -euo pipefail
cd "$(dirname "$0")/.."
stage() { echo "ci-checks: $* ($(date -u +%H:%M:%S), ${SECONDS}s)"; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

stage "dependencies"
scripts/install-deps.sh --lint

stage "clang-format"
scripts/format.sh --check

stage "clang-tidy"
scripts/tidy.sh "${TIDY_BASE:-HEAD~1}"

stage "install and the consumer example"
cmake --install build --prefix "$tmp/install" >/dev/null
cmake -S examples/consumer -B "$tmp/consumer" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$tmp/install" >/dev/null
cmake --build "$tmp/consumer"
"$tmp/consumer/consumer" samples/vase.obj "$tmp/vase.marked.obj"

stage "done"
