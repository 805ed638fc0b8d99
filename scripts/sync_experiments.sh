#!/usr/bin/env bash
# Paper Sec. 4.4 ("attacks against the limit surface") with the cagemark CLI: mark real cages,
# attack a dense version of them, verify with only the suspect and the record, and write
# results/sync/experiments.csv (+ experiments.md, the same as a Markdown table).
#
#   scripts/sync_experiments.sh [CAGEMARK] [DATA_DIR] [OUT_DIR]
#
# Defaults: build/tools/cagemark, tests/data/opensubdiv, results/sync. Keys and every
# intermediate file live in a temporary folder that is removed at the end. The key is a fixed
# test key (written there), so a rerun gives the same table.
#
# EMBED_ARGS (environment) is passed to every embed, e.g. EMBED_ARGS="--layout spectral" for the
# spectral layout (the default, auto, gives symmetric cages the symmetry-aware one); EXTRA_CAGES
# adds cages as NAME:BITS:HEXMESSAGE (e.g. EXTRA_CAGES=catmark_car:32:5ca1ab1e).
#
# Cages: catmark_helmet, catmark_rook, catmark_bishop (CAD-like, creased; 32 bits; the rook
# 8-fold symmetric, so symmetry-aware by default, the helmet and bishop of small groups, so
# spectral), catmark_pawn (a 24-fold surface of revolution, symmetry-aware; 32 bits) and
# loop_icos_semisharp (Loop, 48 vertices: 20 bits, the most it holds at rate 1/2; 2^-20 is
# below the default 1e-6 threshold, so only a perfect decode is "detected").
# Attacks (each chain from the marked cage; seeds fixed):
#   sub2+tri        2 subdivisions + triangulation                       (paper 4.4.1, Fig. 14a)
#   sub2+tri+s3x    ... then simplification to 3x the cage's vertex count (paper: 270 from 86)
#   sub2+tri+s1.3x  ... then simplification to 1.3x                       (paper: 110 from 86)
#   sub3+noise0.4%  3 subdivisions + noise uniform in ±0.4 % of the bbox  (paper 4.4.2, Fig. 15)
#   sub2+smooth3    2 subdivisions + 3 Laplacian smoothing steps (λ = 0.5)
#   sub2+remesh     2 subdivisions + isotropic remeshing at the mean edge length
#   sub2+tri+moved  2 subdivisions + triangulation + random rotation, scale and translation
#   ...+moved       s3x, s1.3x and noise0.4% again, then moved (--similarity) and relabelled
#                   (--reorder), as a copy from other tools would come
#   limit2+tri      2 levels with every vertex on the limit surface (`subdivide --limit`)
#   unmarked        the ORIGINAL cage, 2 subdivisions + triangulation: must be "not detected"
set -euo pipefail
source "$(dirname "$0")/sync_setup.sh"  # CM, DATA, OUT, TMP with the key, vertices()

CSV="$OUT/experiments.csv"
echo "cage,cage_vertices,bits,attack,suspect_vertices,detected,bits_matched,bits_total,correlation_percent,false_alarm_probability,level,mode,iterations,final_residual,sync_ms,verify_ms" > "$CSV"


run_case() {  # cage bits label suspect record
  local cage=$1 bits=$2 label=$3 suspect=$4 record=$5 n=$6
  local sv json ms
  sv=$(vertices "$suspect")
  timed_verify "$suspect" "$record"
  python3 - "$cage" "$n" "$bits" "$label" "$sv" "$ms" "$json" >> "$CSV" <<'PY'
import json, sys
cage, n, bits, label, sv, ms, text = sys.argv[1:8]
j = json.loads(text)
c = j["cages"][0]
s = c.get("synchronisation") or {}
res = s.get("residuals") or []
row = [cage, n, bits, label, sv, "yes" if j["detected"] else "no", c["bits_matched"], c["bits_total"],
       "%.1f" % c["correlation"], "%.3g" % c["false_alarm_probability"], s.get("level", c["correspondence"]),
       s.get("mode", ""), s.get("iterations", 0), "%.3g" % res[-1] if res else "",
       "%.0f" % s.get("timings_ms", {}).get("total", 0.0), ms]
print(",".join(str(x) for x in row))
PY
  tail -1 "$CSV"
}

for spec in catmark_helmet:32:5ca1ab1e catmark_rook:32:5ca1ab1e catmark_bishop:32:5ca1ab1e \
    catmark_pawn:32:5ca1ab1e ${EXTRA_CAGES:-} loop_icos_semisharp:20:ca1ab; do
  IFS=: read -r cage bits message <<< "$spec"
  src="$DATA/$cage.obj"
  [ -f "$src" ] || { echo "skipping $cage: $src is missing" >&2; continue; }
  marked="$TMP/$cage.marked.obj"
  record="$TMP/$cage.record.json"
  "$CM" embed "$src" "$marked" --message "hex:$message" --bits "$bits" --record "$record" \
      --key-file "$TMP/key" --no-distortion ${EMBED_ARGS:-} > /dev/null
  n=$(vertices "$src")
  s3=$(( 3 * n ))
  s13=$(( (13 * n + 5) / 10 ))
  A() { "$CM" attack "$marked" "$TMP/$cage.$1.obj" "${@:2}" > /dev/null; run_case "$cage" "$bits" "$1" "$TMP/$cage.$1.obj" "$record" "$n"; }
  A sub2+tri --subdivide 2 --triangulate
  A sub2+tri+s3x --subdivide 2 --triangulate --simplify-to "$s3"
  A sub2+tri+s1.3x --subdivide 2 --triangulate --simplify-to "$s13"
  A sub3+noise0.4% --subdivide 3 --noise-sym 0.004 --seed 3
  A sub2+smooth3 --subdivide 2 --smooth 3
  A sub2+remesh --subdivide 2 --remesh
  A sub2+tri+moved --subdivide 2 --triangulate --similarity --seed 5
  A sub2+tri+s3x+moved --subdivide 2 --triangulate --simplify-to "$s3" --similarity --reorder --seed 5
  A sub2+tri+s1.3x+moved --subdivide 2 --triangulate --simplify-to "$s13" --similarity --reorder --seed 5
  A sub3+noise0.4%+moved --subdivide 3 --noise-sym 0.004 --similarity --reorder --seed 3
  "$CM" subdivide "$marked" "$TMP/$cage.limit.obj" --levels 2 --limit --triangulate > /dev/null
  run_case "$cage" "$bits" limit2+tri "$TMP/$cage.limit.obj" "$record" "$n"
  "$CM" subdivide "$src" "$TMP/$cage.unmarked.obj" --levels 2 --triangulate > /dev/null
  run_case "$cage" "$bits" unmarked "$TMP/$cage.unmarked.obj" "$record" "$n"
done

# The same as a Markdown table.
python3 - "$CSV" > "$OUT/experiments.md" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
cols = ["cage", "attack", "suspect_vertices", "detected", "bits_matched", "correlation_percent",
        "false_alarm_probability", "level", "mode", "iterations", "final_residual", "sync_ms"]
print("| " + " | ".join(cols) + " |")
print("|" + "---|" * len(cols))
for r in rows:
    r["bits_matched"] = r["bits_matched"] + "/" + r["bits_total"]
    print("| " + " | ".join(r[c] for c in cols) + " |")
PY
echo "wrote $CSV and $OUT/experiments.md"
