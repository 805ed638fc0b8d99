#!/bin/sh
# The symmetrisation table: `cagemark bench` on the five robustness cages and the helmet
# (symmetrise attack and the invariant+affine variant included by default), then make_table.py.
# TRIALS defaults to 20 (the shared 2-core machine; results/robustness used 100).
set -eu
CAGEMARK=${CAGEMARK:-build/tools/cagemark}
TRIALS=${TRIALS:-20}
OUT=${OUT:-results/symmetry}
D=tests/data
"$CAGEMARK" bench $D/opensubdiv/catmark_bishop.obj $D/opensubdiv/catmark_rook.obj \
  $D/opensubdiv/catmark_helmet.obj $D/opensubdiv/catmark_pawn.obj \
  $D/libigl-tutorial-data/decimated-knight.off samples/vase.obj \
  --trials "$TRIALS" --jobs 1 --out "$OUT"
# The asymmetric cage with the earlier table's 100 trials: must match it row for row.
"$CAGEMARK" bench $D/libigl-tutorial-data/decimated-knight.off --trials 100 --jobs 1 \
  --attacks noise,noise-sym,scale,quantize --out "$OUT/knight_100"
mv "$OUT/knight_100/robustness.csv" "$OUT/knight_100_trials.csv"
rm -rf "$OUT/knight_100"
python3 results/symmetry/make_table.py "$OUT" "$OUT/knight_100_trials.csv" > "$OUT/symmetry.md"
cat "$OUT/symmetry.md"
