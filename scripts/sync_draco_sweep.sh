#!/usr/bin/env bash
# How much Draco quantisation a mark survives once the marked cage has been subdivided: each cage
# of paper 4.4 is marked, subdivided twice (`cagemark attack --subdivide 2`, no triangulation:
# Draco triangulates) and Draco-compressed and decoded at Q position bits
# (`--draco Q`: edgebreaker, reordered, duplicates merged), then verified with only the suspect
# (a .drc file) and the record. Writes results/sync/draco_subdivided.csv and .md.
#
#   scripts/sync_draco_sweep.sh [CAGEMARK] [DATA_DIR] [OUT_DIR]
#
# Defaults: build/tools/cagemark, tests/data/opensubdiv, results/sync. The key is a fixed
# test key and Draco is deterministic, so a rerun gives the same table.
set -euo pipefail
source "$(dirname "$0")/sync_setup.sh"  # CM, DATA, OUT, TMP with the key, vertices()
CSV="$OUT/draco_subdivided.csv"
echo "cage,bits,draco_bits,suspect_vertices,detected,bits_matched,bits_total,false_alarm_probability,level,mode,verify_ms" > "$CSV"

for cage in catmark_helmet catmark_rook catmark_bishop loop_icos_semisharp; do
  src="$DATA/$cage.obj"
  [ -f "$src" ] || { echo "skipping $cage: $src is missing" >&2; continue; }
  bits=32 msg=hex:5ca1ab1e
  [ "$cage" = loop_icos_semisharp ] && bits=20 msg=hex:ca1ab  # 48 vertices hold 20 bits
  "$CM" embed "$src" "$TMP/$cage.marked.obj" --message "$msg" --bits "$bits" --record "$TMP/record.json" \
      --key-file "$TMP/key" --no-distortion > /dev/null
  for q in 6 7 8 10 11 14; do
    suspect="$TMP/suspect.drc"
    "$CM" attack "$TMP/$cage.marked.obj" "$suspect" --subdivide 2 --draco "$q" > /dev/null
    timed_verify "$suspect" "$TMP/record.json"
    python3 - "$cage" "$bits" "$q" "$(vertices "$suspect")" "$ms" "$json" >> "$CSV" <<'PY'
import json, sys
cage, bits, q, sv, ms, text = sys.argv[1:7]
j = json.loads(text)
c = j["cages"][0]
s = c.get("synchronisation") or {}
print(",".join(str(x) for x in [cage, bits, q, sv, "yes" if j["detected"] else "no", c["bits_matched"],
                                c["bits_total"], "%.3g" % c["false_alarm_probability"],
                                s.get("level", c["correspondence"]), s.get("mode", ""), ms]))
PY
    tail -1 "$CSV"
  done
done

python3 - "$CSV" > "$OUT/draco_subdivided.md" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
qs = sorted({int(r["draco_bits"]) for r in rows})
print("| cage (2 subdivisions, then Draco) | " + " | ".join("Q = %d" % q for q in qs) + " |")
print("|---|" + "---|" * len(qs))
for cage in dict.fromkeys(r["cage"] for r in rows):
    cells = []
    for q in qs:
        r = next((r for r in rows if r["cage"] == cage and int(r["draco_bits"]) == q), None)
        cells.append("" if r is None else "%s/%s%s (%s)" % (r["bits_matched"], r["bits_total"],
                     "" if r["detected"] == "yes" else ", not detected", r["mode"]))
    print("| %s | %s |" % (cage, " | ".join(cells)))
PY
echo "wrote $CSV and $OUT/draco_subdivided.md" >&2
