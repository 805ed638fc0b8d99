#!/usr/bin/env bash
# How often a simplified or noised suspect that was also moved and relabelled decodes every bit:
# paper 4.4 (b) and (c) under N random poses (`cagemark attack --similarity --reorder --seed K`),
# verified with only the suspect and the record. Writes results/sync/pose_sweep.csv (one row per
# suspect) and pose_sweep.md (the share of poses with every bit, and detected, per case).
#
#   scripts/sync_pose_sweep.sh [CAGEMARK] [DATA_DIR] [OUT_DIR] [POSES]
#
# Defaults: build/tools/cagemark, tests/data/opensubdiv, results/sync, 8 poses. The key is a
# fixed test key and the seeds are 1..POSES, so a rerun gives the same table.
set -euo pipefail
source "$(dirname "$0")/sync_setup.sh"  # CM, DATA, OUT, TMP with the key, vertices()
POSES="${4:-8}"
CSV="$OUT/pose_sweep.csv"
echo "cage,attack,seed,suspect_vertices,detected,bits_matched,bits_total,level,mode,verify_ms" > "$CSV"


for cage in catmark_helmet catmark_rook catmark_bishop; do
  src="$DATA/$cage.obj"
  [ -f "$src" ] || { echo "skipping $cage: $src is missing" >&2; continue; }
  marked="$TMP/$cage.marked.obj"
  record="$TMP/$cage.record.json"
  "$CM" embed "$src" "$marked" --message hex:5ca1ab1e --bits 32 --record "$record" --key-file "$TMP/key" \
      --no-distortion > /dev/null
  n=$(vertices "$src")
  # The unmoved dense suspects once; each pose is then one more attack of them.
  "$CM" attack "$marked" "$TMP/s3x.obj" --subdivide 2 --triangulate --simplify-to $(( 3 * n )) > /dev/null
  "$CM" attack "$marked" "$TMP/s1.3x.obj" --subdivide 2 --triangulate --simplify-to $(( (13 * n + 5) / 10 )) > /dev/null
  "$CM" attack "$marked" "$TMP/noise0.4%.obj" --subdivide 3 --noise-sym 0.004 --seed 3 > /dev/null
  for attack in s3x s1.3x noise0.4%; do
    for seed in $(seq 1 "$POSES"); do
      suspect="$TMP/moved.obj"
      "$CM" attack "$TMP/$attack.obj" "$suspect" --similarity --reorder --seed "$seed" > /dev/null
      timed_verify "$suspect" "$record"
      python3 - "$cage" "$attack" "$seed" "$(vertices "$suspect")" "$ms" "$json" >> "$CSV" <<'PY'
import json, sys
cage, attack, seed, sv, ms, text = sys.argv[1:7]
j = json.loads(text)
c = j["cages"][0]
s = c.get("synchronisation") or {}
print(",".join(str(x) for x in [cage, attack, seed, sv, "yes" if j["detected"] else "no", c["bits_matched"],
                                c["bits_total"], s.get("level", c["correspondence"]), s.get("mode", ""), ms]))
PY
      tail -1 "$CSV"
    done
  done
done

python3 - "$CSV" "$POSES" > "$OUT/pose_sweep.md" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
cases = {}
for r in rows:
    cases.setdefault((r["cage"], r["attack"]), []).append(r)
print("| cage | attack, then moved + relabelled | poses | every bit | detected | bits per pose | median verify |")
print("|---|---|---|---|---|---|---|")
for (cage, attack), rs in cases.items():
    full = sum(r["bits_matched"] == r["bits_total"] for r in rs)
    det = sum(r["detected"] == "yes" for r in rs)
    ms = sorted(int(r["verify_ms"]) for r in rs)[len(rs) // 2]
    bits = " ".join(r["bits_matched"] for r in rs)
    print(f"| {cage} | {attack} | {len(rs)} | {full}/{len(rs)} | {det}/{len(rs)} | {bits} | {ms / 1000:.1f} s |")
PY
echo "wrote $CSV and $OUT/pose_sweep.md"
