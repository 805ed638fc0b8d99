#!/usr/bin/env bash
# CI stage 3, run by .ci/run after scripts/test.sh and scripts/ci-checks.sh: the sanitizer build
# and short fuzzing.
#  1. installs clang and its libFuzzer/sanitizer runtimes (scripts/install-deps.sh --fuzz);
#  2. builds the ASan + UBSan configuration (CAGEMARK_SANITIZE, clang, benches off, the test
#     executables of the labels it runs: CAGEMARK_TEST_LABELS) in $BUILD,
#     with the libFuzzer targets (CAGEMARK_FUZZ) in the same build, so one build serves both.
#     The libraries, the tool and the fuzz targets are instrumented; the test drivers are
#     linked with the sanitizer runtimes only (tests/CMakeLists.txt). Linked by lld: the
#     sanitized executables link ~3x faster than with GNU ld;
#  3. runs every `quick` test under the sanitizers (each module, every format reader and
#     writer, the CLI, verify through synchronisation). The `full` sweeps run without
#     sanitizers in stage 1: under ASan one synchronisation sweep takes minutes (the rook and
#     bishop at two OpenMesh levels 160 s, independent_tools 346 s with every 4th of its cases).
#     ASAN_FULL_STRIDE=N adds every Nth full test (1 = all; each full test then runs every 4th
#     of its cases, tests/case_subset.h). Any ASan/UBSan report or leak aborts the test that
#     made it, so ctest fails;
#  4. runs every fuzz target for FUZZ_SECONDS (scripts/fuzz.sh, FUZZ_JOBS at a time), failing
#     on any crash, sanitizer report, leak, timeout or out-of-memory.
# -O2 with line tables only: symbolised stack traces (file:line) without full debug info. -O2,
# not -O1: the synchronisation code (Eigen, nanoflann and CGAL templates) ran 1.2-2.6x faster
# at -O2 than at -O1 under the sanitizers, and compiles no slower (a sync source: 19 s at -O2,
# 22 s at -O1).
#
# Usage: scripts/ci-hardening.sh   Environment: BUILD (default build-asan), FUZZ_SECONDS
# (default 10: a smoke run; the long campaigns are in results/hardening and results/usd),
# FUZZ_JOBS (default: the number of cores), ASAN_FULL_STRIDE (default 0: none).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build-asan}
FUZZ_SECONDS=${FUZZ_SECONDS:-10}
FUZZ_JOBS=${FUZZ_JOBS:-$(nproc)}
ASAN_FULL_STRIDE=${ASAN_FULL_STRIDE:-0}
stage() { echo "ci-hardening: $* ($(date -u +%H:%M:%S), ${SECONDS}s)"; }

stage "dependencies"
scripts/install-deps.sh --fuzz

stage "sanitizer build in $BUILD"
labels=quick  # the executables of the tests this stage runs
[ "$ASAN_FULL_STRIDE" -eq 0 ] || labels="quick;full"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG" \
  -DCAGEMARK_SANITIZE=ON -DCAGEMARK_FUZZ=ON -DCAGEMARK_BUILD_BENCH=OFF \
  -DCMAKE_EXE_LINKER_FLAGS=-fuse-ld=lld -DCMAKE_SHARED_LINKER_FLAGS=-fuse-ld=lld \
  "-DCAGEMARK_TEST_LABELS=$labels" >/dev/null
cmake --build "$BUILD" -j"$(nproc)"

stage "test suite under ASan + UBSan: every quick test"
# Errors abort (UBSan is compiled with -fno-sanitize-recover); leaks are checked at exit.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1:check_initialization_order=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir "$BUILD" --output-on-failure -j"$(nproc)" -L quick
if [ "$ASAN_FULL_STRIDE" -gt 0 ]; then
  stage "every ${ASAN_FULL_STRIDE}th full test under the sanitizers"
  ctest --test-dir "$BUILD" --output-on-failure -j"$(nproc)" -L full -I "1,,${ASAN_FULL_STRIDE}"
fi

stage "fuzzing, ${FUZZ_SECONDS} s per target, ${FUZZ_JOBS} at a time"
BUILD="$BUILD" FUZZ_JOBS="$FUZZ_JOBS" scripts/fuzz.sh "$FUZZ_SECONDS"

stage "done"
