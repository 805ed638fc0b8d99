#!/usr/bin/env bash
# Bulk verify throughput (issue 5): 1,000 suspects (byte copies, moved/relabelled, noised +
# quantised, Draco round trips, tessellated copies, unrelated meshes) against registries of 1k
# real records (100 assets x 10 recipients, batch embed) and 10k / 100k records (plus synthesised
# decoy records). Writes results/bulk/{throughput,categories,registry_build}.csv and summary.md.
# Takes about an hour on 2 cores; needs ~1.5 GB in the work folder for the 100k registry.
# Usage: scripts/bench_bulk.sh [BUILD_DIR] [bench_bulk options, e.g. --sizes 1000,10000]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
shift || true
cmake -S . -B "$BUILD" -G Ninja -DCAGEMARK_BUILD_BENCH=ON >/dev/null
cmake --build "$BUILD" --target bench_bulk -j"$(nproc)"
mkdir -p results/bulk
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)" | tee results/bulk/load.txt
"$BUILD/bench/bench_bulk" --out results/bulk --jobs 2 "$@"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a results/bulk/load.txt
