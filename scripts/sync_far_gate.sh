#!/usr/bin/env bash
# The far-surface gate's measure (docs/sync.md "Far-surface gate", SyncTuning::far_gate): the
# `far_distance` of marked copies that should still decode — noised in steps up to where the mark
# is lost, stretched per axis, smoothed, simplified, all subdivided then moved and relabelled —
# next to whether verify detected them. Writes OUT/far_gate.csv and OUT/far_gate.md.
#
#   scripts/sync_far_gate.sh [CAGEMARK] [DATA_DIR] [OUT_DIR]
#
# Defaults: build/tools/cagemark, tests/data/opensubdiv, results/sync. Fixed test key and seeds:
# a rerun gives the same table.
set -euo pipefail
# shellcheck source=scripts/sync_setup.sh
source "$(dirname "$0")/sync_setup.sh"
CSV="$OUT/far_gate.csv"
echo "cage,attack,suspect_vertices,detected,bits_matched,bits_total,far_distance,rejected" > "$CSV"

row() {  # cage label suspect record
  timed_verify "$3" "$4"
  python3 - "$1" "$2" "$(vertices "$3")" "$json" >> "$CSV" <<'PY'
import json, sys
cage, label, sv, text = sys.argv[1:5]
j = json.loads(text)
c = j["cages"][0]
s = c.get("synchronisation") or {}
far = s.get("far_distance")
why = (s.get("rejected") or "").split(":")[0]
print(",".join([cage, label, sv, "yes" if j["detected"] else "no", str(c["bits_matched"]),
                str(c["bits_total"]), "%.4f" % far if far else "", why]))
PY
  tail -1 "$CSV"
}

for spec in catmark_rook:32:5ca1ab1e catmark_helmet:32:5ca1ab1e catmark_bishop:32:5ca1ab1e \
    catmark_pawn:32:5ca1ab1e loop_icos_semisharp:20:ca1ab; do
  IFS=: read -r cage bits message <<< "$spec"
  src="$DATA/$cage.obj"
  [ -f "$src" ] || { echo "skipping $cage: $src is missing" >&2; continue; }
  marked="$TMP/$cage.marked.obj"
  record="$TMP/$cage.record.json"
  "$CM" embed "$src" "$marked" --message "hex:$message" --bits "$bits" --record "$record" \
      --key-file "$TMP/key" --no-distortion > /dev/null
  s13=$(( (13 * $(vertices "$src") + 5) / 10 ))
  A() {
    "$CM" attack "$marked" "$TMP/s.obj" "${@:2}" --similarity --reorder --seed 5 > /dev/null
    row "$cage" "$1" "$TMP/s.obj" "$record"
  }
  for e in 0.004 0.008 0.016 0.03; do A "sub3+noise$e" --subdivide 3 --noise-sym "$e"; done
  for s in 0.1 0.25 0.3; do A "sub2+scale$s" --subdivide 2 --triangulate --scale "$s"; done
  A sub2+smooth10 --subdivide 2 --smooth 10
  A "sub2+s1.3x" --subdivide 2 --triangulate --simplify-to "$s13"
  A sub2+remesh --subdivide 2 --remesh
done

python3 - "$CSV" "$OUT/far_gate.md" "$CM" <<'PY'
import csv, subprocess, sys
rows = list(csv.DictReader(open(sys.argv[1])))
version = subprocess.run([sys.argv[3], "--version"], capture_output=True, text=True).stdout.strip()
with open(sys.argv[2], "w") as f:
    f.write("# Far-surface gate: `far_distance` of marked copies (scripts/sync_far_gate.sh)\n\n")
    f.write("Each copy subdivided, attacked, moved and relabelled (`--similarity --reorder --seed 5`),"
            " verified with only the suspect and the record (%s). `far_distance`: the median"
            " distance of (up to 500 of) the suspect's vertices to the level-2 surface at the moment search's"
            " nearest pose after its affine refinement, x the side; empty when the search did not"
            " run (the suspect settled at the identity start or step 1 answered). Gate 0.012"
            " (or 4.5 marks).\n\n" % version)
    f.write("| cage | attack | suspect vertices | detected | bits | far_distance | rejected |\n")
    f.write("|---|---|---|---|---|---|---|\n")
    for r in rows:
        f.write("| %s | %s | %s | %s | %s/%s | %s | %s |\n" % (
            r["cage"], r["attack"], r["suspect_vertices"], r["detected"], r["bits_matched"],
            r["bits_total"], r["far_distance"] or "-", r["rejected"] or "-"))
    far = [float(r["far_distance"]) for r in rows if r["far_distance"] and r["detected"] == "yes"]
    if far:
        f.write("\nDetected copies: far_distance %.4f-%.4f over %d rows.\n" % (min(far), max(far), len(far)))
PY
echo "wrote $CSV and $OUT/far_gate.md"
