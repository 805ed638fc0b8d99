#!/usr/bin/env bash
# Times `cagemark embed` on USD inputs of tests/data, RUNS times each, and prints the median of
# each phase of its --json timings_ms: read (parse the layer or stack), spectral (the cage's
# eigenbasis), embed (the mark), serialize (the in-place points write), write (files staged
# and renamed), self_check (re-read and verify), total. No distortion measure (--no-distortion).
#   results/usd/bench_usd.sh [CAGEMARK (default build/tools/cagemark)] [RUNS (default 5)]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cagemark=${1:-$root/build/tools/cagemark}
runs=${2:-5}
data=$root/tests/data/usd/openchessset/assets
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf 'key-for-the-usd-bench-0123456789\n' > "$work/key"
chmod 600 "$work/key"
inputs=("$data/Pawn/Pawn_geom.usd" "$data/Rook/Rook_geom.usd" "$data/Rook/Rook.usd")
printf 'input\tbytes\tvertices\tread_ms\tspectral_ms\tembed_ms\tserialize_ms\twrite_ms\tself_check_ms\ttotal_ms\n'
for in in "${inputs[@]}"; do
  rel=${in#"$root/"}
  bytes=$(stat -c %s "$in")
  for r in $(seq "$runs"); do
    mkdir -p "$work/$r"
    "$cagemark" embed "$in" "$work/$r/out.usd" -m hex:c0ffee42 --key-file "$work/key" --no-distortion --json > "$work/$r.json"
  done
  python3 - "$rel" "$bytes" "$work" "$runs" <<'PY'
import json, statistics, sys
rel, size, work, runs = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
reps = [json.load(open("%s/%d.json" % (work, r))) for r in range(1, runs + 1)]
med = lambda k: "%.1f" % statistics.median(x["timings_ms"].get(k, 0.0) for x in reps)
cols = ["read", "spectral", "embed", "serialize", "write", "self_check", "total"]
print("\t".join([rel, size, str(reps[0]["cages"][0]["vertices"])] + [med(k) for k in cols]))
PY
done
