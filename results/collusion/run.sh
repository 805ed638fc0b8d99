#!/bin/sh
# Collusion among 1,000 recipients of one asset (issue: averaging 2 recipients' copies names
# both, 3 names at least one, no innocent named). Marks one cage for recipients r0000..r0999
# into one registry (the batch embed's recipient messages), then verifies averages of 2 and 3
# copies, single copies and the unmarked original with `verify --registry` and tabulates the
# colluders named. Usage: results/collusion/run.sh [CAGEMARK] [ASSET] [RECIPIENTS] [TRIALS]
# (OUT: the folder for collusion.csv / collusion.md, default this one; WORK: the copies.)
set -eu
CAGEMARK=${1:-build/tools/cagemark}
ASSET=${2:-tests/data/libigl-tutorial-data/decimated-knight.off}
N=${3:-1000}
TRIALS=${4:-10}
HERE=$(cd "$(dirname "$0")" && pwd)
WORK=${WORK:-$(mktemp -d)}
mkdir -p "$WORK/copies"
KEY="$WORK/key"
[ -f "$KEY" ] || { head -c 32 /dev/urandom > "$KEY"; chmod 600 "$KEY"; }
REG="$WORK/marks.db"
# OBJ copies: the averaging script reads OBJ.
ext=obj
i=0
while [ $i -lt "$N" ]; do
  r=$(printf 'r%04d' $i)
  out="$WORK/copies/$r.$ext"
  [ -f "$out" ] || "$CAGEMARK" embed "$ASSET" "$out" --registry "$REG" --recipient "$r" --key-file "$KEY" \
      --no-distortion --no-self-check > /dev/null
  i=$((i + 1))
done
OUT=${OUT:-$HERE}
mkdir -p "$OUT"
CSV="$OUT/collusion.csv"
echo "case,trial,colluders,named,named_colluders,named_innocents,best_false_alarm_probability,detected,screened,records_searched" > "$CSV"
# Deterministic choices of colluders (trial t: recipients spread over the list).
pick() {  # pick COUNT TRIAL -> recipient ids
  c=$1; t=$2; j=0
  while [ $j -lt "$c" ]; do printf 'r%04d ' $(( (t * 97 + j * 331 + 13) % N )); j=$((j + 1)); done
}
run_case() {  # run_case NAME COUNT TRIAL
  name=$1; count=$2; t=$3
  ids=$(pick "$count" "$t")
  files=""
  for r in $ids; do files="$files $WORK/copies/$r.$ext"; done
  suspect="$WORK/suspect_${name}_$t.$ext"
  if [ "$count" -eq 0 ]; then cp "$ASSET" "$suspect.off"; suspect="$suspect.off"
  else python3 "$HERE/average_obj.py" "$suspect" $files; fi
  "$CAGEMARK" verify "$suspect" --registry "$REG" --key-file "$KEY" --jsonl > "$WORK/line.json" || true
  python3 - "$WORK/line.json" "$name" "$t" "$count" "$ids" >> "$CSV" <<'PY'
import json, sys
line = json.loads(open(sys.argv[1]).readline())
name, t, count, ids = sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5].split()
col = line.get("collusion", {})
named = [c["recipient"] for c in col.get("colluders", [])]
good = [r for r in named if r in ids]
bad = [r for r in named if r not in ids]
best = min([c["false_alarm_probability"] for c in col.get("colluders", [])] + [1.0])
print(f"{name},{t},{count},{len(named)},{len(good)},{len(bad)},{best:.3g},{str(line['detected']).lower()},"
      f"{col.get('screened', 0)},{col.get('records_searched', 0)}")
PY
}
t=0
while [ $t -lt "$TRIALS" ]; do
  run_case pair 2 $t; run_case trio 3 $t; run_case single 1 $t
  [ $t -lt 3 ] && run_case unmarked 0 $t
  t=$((t + 1))
done
python3 - "$CSV" "$N" "$ASSET" > "$OUT/collusion.md" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print(f"# Collusion among {sys.argv[2]} recipients of `{sys.argv[3]}`\n")
print("Made by `results/collusion/run.sh` (verify --registry on averaged OBJ copies; threshold 1e-6).\n")
print("| case | trials | all colluders named | at least one named | innocents named | worst best FAP |")
print("|---|---|---|---|---|---|")
for case in ["single", "pair", "trio", "unmarked"]:
    rs = [r for r in rows if r["case"] == case]
    if not rs: continue
    k = int(rs[0]["colluders"])
    allnamed = sum(1 for r in rs if int(r["named_colluders"]) == k and k > 0)
    one = sum(1 for r in rs if int(r["named_colluders"]) >= 1)
    bad = sum(int(r["named_innocents"]) for r in rs)
    worst = max(float(r["best_false_alarm_probability"]) for r in rs)
    print(f"| {case} ({k}) | {len(rs)} | {allnamed} | {one} | {bad} | {worst:.3g} |")
PY
cat "$OUT/collusion.md"
