#!/usr/bin/env bash
# CI stage 3, run by .ci/run after scripts/test.sh and scripts/ci-checks.sh: the sanitizer build
# and short fuzzing.
#  1. installs clang and its libFuzzer/sanitizer runtimes (scripts/install-deps.sh --fuzz);
#  2. builds the ASan + UBSan configuration (CAGEMARK_SANITIZE, clang, benches off) in $BUILD,
#     with the libFuzzer targets (CAGEMARK_FUZZ) in the same build, so one build serves both;
#  3. runs the suite under the sanitizers: every `quick` test and every ASAN_FULL_STRIDE-th
#     `full` test (default 4; 1 = all of them), each full test itself running every 4th of its
#     cases in this build (tests/case_subset.h). The whole suite runs without sanitizers in
#     stage 1; under ASan the long synchronisation sweeps take 40-90 s each, and all of them
#     would take the run past its time limit. Any ASan/UBSan report or leak aborts the test that
#     made it, so ctest fails;
#  4. runs every fuzz target for FUZZ_SECONDS (scripts/fuzz.sh, FUZZ_JOBS at a time), failing
#     on any crash, sanitizer report, leak, timeout or out-of-memory.
# -O2 with line tables only: symbolised stack traces (file:line) without full debug info. -O2,
# not -O1: the suite under the sanitizers is dominated by the synchronisation tests (Eigen,
# nanoflann and CGAL templates), which ran 1.2-2.6x faster at -O2 than at -O1 (the turn sweep
# test 9.0 -> 3.5 s, the hidden-symmetry test 73 -> 62 s, one core each), for a build a few
# minutes longer.
#
# Usage: scripts/ci-hardening.sh   Environment: BUILD (default build-asan), FUZZ_SECONDS
# (default 20), FUZZ_JOBS (default: the number of cores).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build-asan}
FUZZ_SECONDS=${FUZZ_SECONDS:-20}
FUZZ_JOBS=${FUZZ_JOBS:-$(nproc)}
ASAN_FULL_STRIDE=${ASAN_FULL_STRIDE:-4}
stage() { echo "ci-hardening: $* ($(date -u +%H:%M:%S), ${SECONDS}s)"; }

stage "dependencies"
scripts/install-deps.sh --fuzz

stage "sanitizer build in $BUILD"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG" \
  -DCAGEMARK_SANITIZE=ON -DCAGEMARK_FUZZ=ON -DCAGEMARK_BUILD_BENCH=OFF >/dev/null
cmake --build "$BUILD" -j"$(nproc)"

stage "test suite under ASan + UBSan: every quick test, every ${ASAN_FULL_STRIDE}th full test"
# Errors abort (UBSan is compiled with -fno-sanitize-recover); leaks are checked at exit.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1:check_initialization_order=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir "$BUILD" --output-on-failure -j"$(nproc)" -L quick
ctest --test-dir "$BUILD" --output-on-failure -j"$(nproc)" -L full -I "1,,${ASAN_FULL_STRIDE}"

stage "fuzzing, ${FUZZ_SECONDS} s per target, ${FUZZ_JOBS} at a time"
BUILD="$BUILD" FUZZ_JOBS="$FUZZ_JOBS" scripts/fuzz.sh "$FUZZ_SECONDS"

stage "done"
