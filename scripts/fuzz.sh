#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan, fuzz/) and runs each for a bounded time.
# Fails (exit 1) when any target reports a crash, a sanitizer error, a leak, a timeout or an
# out-of-memory; the input that did it is in $BUILD/fuzz-artifacts/<target>/ — minimise it
# (`$BUILD/fuzz/<target> -minimize_crash=1 -runs=10000 <file>`), fix the bug and add the
# minimised file to tests/corpus/fuzz/<target>/ (replayed by tests/test_fuzz_replay.cpp).
#
# Usage: scripts/fuzz.sh [SECONDS_PER_TARGET (default 30)] [TARGET...]   (default: all targets)
# Environment: BUILD (default build-fuzz) — the build folder; CI passes build-asan, whose
# sanitizer build carries the fuzz targets too. FUZZ_JOBS (default 1) — targets run at a time
# (one core each).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-30}
shift || true
BUILD=${BUILD:-build-fuzz}
ALL=(fuzz_obj fuzz_off fuzz_ply fuzz_gltf fuzz_glb fuzz_drc fuzz_usda fuzz_usdc fuzz_usdz fuzz_record
     fuzz_viterbi fuzz_registry fuzz_walker)
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=("${ALL[@]}")

# clang and its libFuzzer/sanitizer runtimes (optional for the rest of cagemark).
scripts/install-deps.sh --fuzz >/dev/null
if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCAGEMARK_SANITIZE=ON -DCAGEMARK_FUZZ=ON -DCAGEMARK_BUILD_BENCH=OFF >/dev/null
fi
cmake --build "$BUILD" -j"$(nproc)" --target "${TARGETS[@]}" cagemark

# Seeds: public test files, samples, the bad corpus, earlier findings, generated records.
python3 scripts/fuzz_corpus.py "$BUILD/fuzz-seeds" --cagemark "$BUILD/tools/cagemark" >/dev/null

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
dict_of() {
  case $1 in
    fuzz_obj) echo fuzz/dict/obj.dict ;;
    fuzz_off) echo fuzz/dict/off.dict ;;
    fuzz_ply) echo fuzz/dict/ply.dict ;;
    fuzz_gltf | fuzz_record) echo fuzz/dict/json.dict ;;
    fuzz_glb) echo fuzz/dict/glb.dict ;;
    fuzz_drc) echo fuzz/dict/drc.dict ;;
    fuzz_usda) echo fuzz/dict/usda.dict ;;
    fuzz_registry) echo fuzz/dict/sqlite.dict ;;
    fuzz_usdc) echo fuzz/dict/usdc.dict ;;
    fuzz_usdz) echo fuzz/dict/usdz.dict ;;
    *) echo "" ;;
  esac
}

run_one() {
  local t=$1 work="$BUILD/fuzz-corpus/$t" art="$BUILD/fuzz-artifacts/$t" dict
  mkdir -p "$work" "$art"
  dict=$(dict_of "$t")
  # -timeout: one input may take 30 s at most (a hang is a finding; ASan runs are slow);
  # -rss_limit_mb / -malloc_limit_mb: a decompression bomb or a trusted declared size is one.
  # Registries: an SQLite file of one small record is ~100 KB (4 KiB pages, one per table and
  # index), so that target takes longer inputs.
  local max_len=65536
  [ "$t" = fuzz_registry ] && max_len=262144
  "$BUILD/fuzz/$t" -max_total_time="$SECONDS_PER_TARGET" -timeout=30 -rss_limit_mb=2048 \
    -malloc_limit_mb=1024 -max_len="$max_len" -print_final_stats=1 ${dict:+-dict=$dict} \
    -artifact_prefix="$art/" "$work" "$BUILD/fuzz-seeds/$t" >"$BUILD/fuzz-$t.log" 2>&1
}

report() {  # one line per target, from its log and status file
  local t=$1 runs cov
  runs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$BUILD/fuzz-$t.log" | awk '{print $2}' | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$BUILD/fuzz-$t.log" | tail -1 | awk '{print $2}')
  printf 'fuzz: %-13s %-6s %4ss  %9s runs  cov %s\n' "$t" "$(cut -d' ' -f1 "$BUILD/fuzz-$t.status")" \
    "$(cut -d' ' -f2 "$BUILD/fuzz-$t.status")" "${runs:-?}" "${cov:-?}"
}
timed() {
  local t=$1 start=$(date +%s) st=ok
  run_one "$t" || st=FAILED
  echo "$st $(( $(date +%s) - start ))" >"$BUILD/fuzz-$t.status"
}

FUZZ_JOBS=${FUZZ_JOBS:-1}
echo "fuzz: ${#TARGETS[@]} targets x ${SECONDS_PER_TARGET} s, $FUZZ_JOBS at a time (logs: $BUILD/fuzz-<target>.log)"
for t in "${TARGETS[@]}"; do
  timed "$t" &
  while [ "$(jobs -rp | wc -l)" -ge "$FUZZ_JOBS" ]; do wait -n || true; done
done
wait
failed=()
for t in "${TARGETS[@]}"; do
  report "$t"
  grep -q '^ok' "$BUILD/fuzz-$t.status" || failed+=("$t")
done
if [ ${#failed[@]} -gt 0 ]; then
  for t in "${failed[@]}"; do
    echo "---- $t: last lines of $BUILD/fuzz-$t.log"
    tail -40 "$BUILD/fuzz-$t.log"
  done
  echo "fuzz: FAILED: ${failed[*]} (inputs in $BUILD/fuzz-artifacts/)"
  exit 1
fi
echo "fuzz: all targets clean"
