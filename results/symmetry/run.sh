#!/bin/sh
# The symmetrisation table: `cagemark bench` on the five robustness cages (symmetrise attack and
# the invariant+affine variant included by default), then make_table.py. TRIALS defaults to 20
# (the shared 2-core machine; results/robustness used 100).
set -eu
CAGEMARK=${CAGEMARK:-build/tools/cagemark}
TRIALS=${TRIALS:-20}
OUT=${OUT:-results/symmetry}
D=tests/data
"$CAGEMARK" bench $D/opensubdiv/catmark_bishop.obj $D/opensubdiv/catmark_rook.obj \
  $D/opensubdiv/catmark_pawn.obj $D/libigl-tutorial-data/decimated-knight.off samples/vase.obj \
  --trials "$TRIALS" --jobs 1 --out "$OUT"
python3 results/symmetry/make_table.py "$OUT" > "$OUT/symmetry.md"
cat "$OUT/symmetry.md"
