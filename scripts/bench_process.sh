#!/usr/bin/env bash
# Whole-process timings of `cagemark embed` and `verify` (read, embed, self-check, write,
# record) on generated torus cages of ~200, ~1k, ~10k and ~100k vertices: median wall time
# of 5 runs (3 for 100k) and peak RSS, written to results/performance.csv.
# Usage: scripts/bench_process.sh [build/tools/cagemark]
set -euo pipefail
cd "$(dirname "$0")/.."
CM=${1:-build/tools/cagemark}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
head -c 32 /dev/urandom | base64 > "$T/key"; chmod 600 "$T/key"
out=results/performance.csv
echo "vertices,command,runs,median_wall_s,max_rss_mb,machine" > "$out"
machine="$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
for spec in "20 10" "50 20" "200 50" "500 200"; do
  set -- $spec
  n=$(( $1 * $2 ))
  python3 scripts/make_samples.py --torus $1 $2 "$T/t$n.obj" >/dev/null
  runs=5; [ $n -ge 100000 ] && runs=3
  for cmd in embed verify; do
    walls=(); rss=0
    for r in $(seq $runs); do
      if [ $cmd = embed ]; then
        args=(embed "$T/t$n.obj" "$T/m$n.obj" -m hex:c0ffee42 --key-file "$T/key")
      else
        args=(verify "$T/m$n.obj" --record "$T/m$n.obj.cagemark.json" --key-file "$T/key")
      fi
      /usr/bin/time -f "%e %M" -o "$T/time" "$CM" "${args[@]}" >/dev/null
      read -r w m < "$T/time"
      walls+=("$w"); [ "$m" -gt "$rss" ] && rss=$m
    done
    med=$(printf '%s\n' "${walls[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
    echo "$n,$cmd,$runs,$med,$((rss / 1024)),$machine" | tee -a "$out"
  done
done
