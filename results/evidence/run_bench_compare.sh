#!/usr/bin/env bash
# Robustness with the format 2 keyed tables against the format 1 ones: the same bench (cages,
# attacks, strengths, variants, trials, seed) run by a build of the last commit before the
# change (OLD) and by this one (NEW), compared cell by cell.
# Usage: results/evidence/run_bench_compare.sh OLD_CAGEMARK NEW_CAGEMARK [TRIALS]
set -euo pipefail
old=$1 new=$2 trials=${3:-100}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
work=$(mktemp -d)
cages=("$root/samples/vase.obj" "$root/tests/data/opensubdiv/catmark_pawn.obj")
"$old" bench "${cages[@]}" --trials "$trials" --jobs 1 --out "$work/old" >/dev/null
"$new" bench "${cages[@]}" --trials "$trials" --jobs 1 --out "$work/new" >/dev/null
cp "$work/old/robustness.csv" "$here/robustness_format1_tables.csv"
cp "$work/new/robustness.csv" "$here/robustness_format2_tables.csv"
python3 "$here/compare_robustness.py" "$here/robustness_format1_tables.csv" "$here/robustness_format2_tables.csv" \
  > "$here/robustness_compare.md"
rm -rf "$work"
tail -n 3 "$here/robustness_compare.md"
