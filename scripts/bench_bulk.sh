#!/usr/bin/env bash
# Bulk verify throughput: 1,000 suspects (byte copies, moved/relabelled, noised + quantised,
# Draco round trips, tessellated copies, unrelated meshes) against registries of 1k real records
# (100 assets x 10 recipients, batch embed) and 10k / 100k records (plus synthesised decoy
# records), once per registry kind:
#   adversarial  decoys are look-alikes (deformed variants) of the real assets' own base cages;
#   distinct     decoys are shapes of their own (bumpy tori of 54 topologies).
# Writes results/bulk/<kind>/{throughput,categories,registry_build}.csv and summary.md, and
# results/bulk/summary.md with both tables. The suspects/s "CPU time" column is the rate a
# dedicated 2-core machine reaches (the run's CPU seconds over 2 cores, the once-per-run registry
# check left out and reported beside it); wall-clock rates depend on the machine's other load.
# On a loaded 2-core machine the full run takes hours (each 100k registry alone 25-35 minutes to
# build): cut it with --suspects-per-size (e.g. 200,200,100) or --sizes. Needs ~6 GB in the work
# folder (default $TMPDIR/cagemark_bench_bulk) for the two 100k registries.
# The registries are kept in the work folder ($BENCH_BULK_WORK, default
# $TMPDIR/cagemark_bench_bulk) and reused by later runs (they depend on the bench's seeds and the
# record format, not on the identification code); FRESH=1 deletes them first. KINDS selects the
# registry kinds run (default "adversarial distinct"); results/bulk/summary.md gathers every
# kind's latest tables.
# Usage: [FRESH=1] [KINDS=adversarial] scripts/bench_bulk.sh [BUILD_DIR] [bench_bulk options, e.g. --suspects-per-size 200,200,100]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
shift || true
WORK=${BENCH_BULK_WORK:-${TMPDIR:-/tmp}/cagemark_bench_bulk}
KINDS=${KINDS:-adversarial distinct}
cmake -S . -B "$BUILD" -G Ninja -DCAGEMARK_BUILD_BENCH=ON >/dev/null
cmake --build "$BUILD" --target bench_bulk -j"$(nproc)"
if [ "${FRESH:-0}" = 1 ]; then rm -rf "$WORK"; fi
mkdir -p results/bulk
# The second kind reuses the first's 1k registry and suspects (same seeds), not its decoys.
for kind in $KINDS; do
  mkdir -p "results/bulk/$kind"
  echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)" | tee "results/bulk/$kind/load.txt"
  /usr/bin/time -v "$BUILD/bench/bench_bulk" --out "results/bulk/$kind" --work "$WORK" --reuse 1 \
    --registry-kind "$kind" --jobs 2 --suspects-per-size 1000,1000,300 "$@" \
    2> >(tee "results/bulk/$kind/bench.log" >&2)
  echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "results/bulk/$kind/load.txt"
done
{
  echo "# Bulk identification throughput (scripts/bench_bulk.sh $*)"
  echo
  for kind in adversarial distinct; do
    [ -f "results/bulk/$kind/summary.md" ] || continue
    echo "## $kind registry"
    echo
    cat "results/bulk/$kind/summary.md"
    echo
  done
} > results/bulk/summary.md
