#!/usr/bin/env bash
# Levels of detail made by the real tools, verified (results/lod/README.md):
#   scripts/lod_tools.sh CAGEMARK_BINARY [OUT_DIR] [WORK_DIR]
# Marks the Duck (GLB), the two-mesh Cesium Milk Truck (glTF), the OpenSubdiv pawn and the
# libigl knight (converted to GLB) as scripts/independent_tools.sh does, simplifies each marked
# copy AND its unmarked original with
#   gltf-transform simplify --ratio R --error 0.01   (meshoptimizer, per primitive, float)
#   gltfpack -si R                                   (meshoptimizer, 14-bit positions by default)
#   Blender's Decimate modifier, Collapse, ratio R   (scripts/blender_decimate.py; when blender is
#                                                     installed, Debian 12: 3.4.1)
# for R = 0.75 0.5 0.25 and verifies every result against the marked copy's record. Writes
# OUT_DIR/tools.csv (one row per suspect: asset, copy, tool, ratio, vertex ratio got, bits per
# cage, mark strength per cage, detected, false-alarm probability, correspondence, verify wall
# and CPU seconds) and OUT_DIR/tools.md (the table). Default OUT_DIR results/lod. Run by hand
# (about 3 minutes on 2 cores, 10 with Blender); the npm tools come from scripts/independent_tools.sh's prefix
# ($CAGEMARK_TOOLS_PREFIX, default <build>/indep-tools), installed there on first use.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cagemark=$(cd "$(dirname "${1:?usage: $0 CAGEMARK_BINARY [OUT_DIR] [WORK_DIR]}")" && pwd)/$(basename "$1")
out=$(mkdir -p "${2:-$root/results/lod}" && cd "${2:-$root/results/lod}" && pwd)
work=${3:-$(mktemp -d)}
data=${CAGEMARK_TEST_DATA:-$root/tests/data}
prefix=${CAGEMARK_TOOLS_PREFIX:-$(dirname "$(dirname "$cagemark")")/indep-tools}
if [ ! -x "$prefix/node_modules/.bin/gltf-transform" ] || [ ! -x "$prefix/node_modules/.bin/gltfpack" ]; then
  npm install --prefix "$prefix" --no-audit --no-fund --loglevel=error \
    "@gltf-transform/cli@4.5.1" "gltfpack@1.3.0" >&2
fi
gt=$prefix/node_modules/.bin/gltf-transform
gp=$prefix/node_modules/.bin/gltfpack
mkdir -p "$work"
cd "$work"
printf 'Y2FnZW1hcmsvaW5kZXBlbmRlbnQtdG9vbHMvdGVzdC1rZXkvMDE=\n' > key
chmod 600 key
mkdir -p orig/truck marked/truck lods
cp "$data/draco-testdata/KhronosSampleModels/Duck/glTF_Binary/Duck.glb" orig/duck.glb
cp "$data/draco-testdata/CesiumMilkTruck/glTF/"* orig/truck/
"$cagemark" convert "$data/opensubdiv/catmark_pawn.obj" orig/pawn.glb > /dev/null 2>&1
"$cagemark" convert "$data/libigl-tutorial-data/decimated-knight.off" orig/knight.glb > /dev/null 2>&1
file_of() { [ "$2" = truck ] && echo "$1/truck/CesiumMilkTruck.gltf" || echo "$1/$2.glb"; }
for a in duck truck pawn knight; do
  "$cagemark" embed "$(file_of orig $a)" "$(file_of marked $a)" -m hex:c0ffee42 --bits 32 --key-file key > /dev/null
done
vertices() { "$cagemark" inspect "$1" | sed -n 's/^  cage [^:]*: \([0-9]*\) vertices.*/\1/p' | awk '{ n += $1 } END { print n }'; }
summary='
let s = ""; process.stdin.on("data", d => s += d).on("end", () => {
  let j; try { j = JSON.parse(s); } catch (e) { console.log("-,-,0,1,no JSON"); return; }
  const c = j.cages || [];
  console.log([c.map(x => `${x.bits_matched}/${x.bits_total}`).join(" "),
               c.map(x => x.mark_strength.toFixed(2)).join(" "), j.detected ? 1 : 0,
               j.false_alarm_probability.toPrecision(2),
               [...new Set(c.map(x => x.correspondence))].join(" ")].join(","));
});'
tools=("gltf-transform simplify" "gltfpack -si")
if command -v blender > /dev/null; then tools+=("blender decimate"); else echo "lod_tools: no blender: its rows are left out" >&2; fi
csv=$out/tools.csv
echo "asset,copy,tool,ratio,vertex_ratio,bits,mark_strength,detected,false_alarm_probability,correspondence,wall_s,cpu_s" > "$csv"
for a in duck truck pawn knight; do
  record=$(file_of marked $a).cagemark.json
  full=$(vertices "$(file_of marked $a)")
  for copy in marked orig; do
    in=$(file_of $copy $a)
    for r in 0.75 0.5 0.25; do
      for tool in "${tools[@]}"; do
        o=lods/$a.$copy.$(echo "$tool" | tr -c 'a-z' _)$r.glb
        case $tool in
          "gltfpack -si") "$gp" -i "$in" -o "$o" -si $r > /dev/null 2>&1 ;;
          "gltf-transform simplify") "$gt" simplify "$in" "$o" --ratio $r --error 0.01 > /dev/null 2>&1 ;;
          "blender decimate") blender -b --factory-startup --python "$root/scripts/blender_decimate.py" -- "$in" "$o" $r > blender.log 2>&1 ;;
        esac
        vr=$(awk -v a="$(vertices "$o")" -v b="$full" 'BEGIN { printf "%.3f", a / b }')
        /usr/bin/time -f "%e %U %S" -o time.txt "$cagemark" verify "$o" --record "$record" --key-file key --json > verify.json 2>/dev/null || true
        read -r wall user sys < <(tail -n 1 time.txt)  # after "Command exited with..." if exit 1
        line=$(node -e "$summary" < verify.json)
        cpu=$(awk -v u="$user" -v s="$sys" 'BEGIN { printf "%.2f", u + s }')
        echo "$a,$([ $copy = orig ] && echo unmarked || echo marked),$tool,$r,$vr,$line,$wall,$cpu" | tee -a "$csv"
      done
    done
  done
done
python3 - "$csv" "$out/tools.md" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
with open(sys.argv[2], "w") as f:
    f.write("| asset | copy | tool | ratio | vertices kept | bits per cage | mark strength | detected | p | correspondence | CPU s |\n")
    f.write("|---|---|---|---|---|---|---|---|---|---|---|\n")
    for r in rows:
        f.write(f"| {r['asset']} | {r['copy']} | {r['tool']} | {r['ratio']} | {float(r['vertex_ratio']):.0%} | {r['bits']} | "
                f"{r['mark_strength']} | {'yes' if r['detected'] == '1' else 'no'} | {r['false_alarm_probability']} | "
                f"{r['correspondence']} | {r['cpu_s']} |\n")
PY
echo "wrote $csv and $out/tools.md"
