#!/usr/bin/env bash
# Reproduces results/draco (the Draco / KHR_mesh_quantization sweep of docs/formats.md):
#   scripts/draco_sweep.sh [CAGEMARK_BINARY] [OUT_DIR]
# defaults build/tools/cagemark and results/draco. Four `cagemark bench-draco` runs, at once
# (each with its own threads), each in its own sub-folder (draco_sweep.csv, draco_summary.csv/.md,
# one SVG per cage), 32-bit payload, the bench's default seed (2007):
#   duck/    Duck.glb (2108 cage vertices), 4 trials;
#   truck/   CesiumMilkTruck.gltf (two meshes, 1066 and 388 cage vertices), 8 trials;
#   bunny/   the Stanford bunny of libigl (bunny.off, 3485 vertices), 8 trials;
#   cages/   OpenSubdiv cages (catmark_pawn, catmark_bishop, catmark_helmet) and the decimated
#            knight (decimated-knight.off), 8 trials each;
# (ONLY="truck cages" runs just those and merges with the folders already there), then merged
# into OUT_DIR/draco_sweep.csv and OUT_DIR/draco_summary.csv/.md. The trial counts
# keep the whole sweep near 10 CPU minutes (docs/formats.md gives the measured time). BoxTextured
# (8 cage vertices) is too small for any payload worth the name and is not swept.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cagemark=${1:-$root/build/tools/cagemark}
out=${2:-$root/results/draco}
data=${CAGEMARK_TEST_DATA:-$root/tests/data}
jobs=${JOBS:-0}
if [ ! -d "$data/draco-testdata" ]; then
  echo "draco_sweep: test data not found at $data" >&2
  exit 1
fi
mkdir -p "$out"

run() {  # run SUBDIR TRIALS ASSETS...
  local sub=$1 trials=$2
  shift 2
  case " ${ONLY:-duck truck bunny cages} " in *" $sub "*) ;; *) return 0 ;; esac
  echo "== bench-draco $sub: $trials trials: $*" >&2
  /usr/bin/time -f "$sub: %e s wall, %U s user, %S s system" \
    nice -n 5 "$cagemark" bench-draco "$@" --trials "$trials" --jobs "$jobs" --out "$out/$sub" \
    > "$out/$sub.log" 2>&1
  cat "$out/$sub.log" >&2
}

run duck 4 "$data/draco-testdata/KhronosSampleModels/Duck/glTF_Binary/Duck.glb" &
run truck 8 "$data/draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf" &
run bunny 8 "$data/libigl-tutorial-data/bunny.off" &
run cages 8 \
  "$data/opensubdiv/catmark_pawn.obj" \
  "$data/opensubdiv/catmark_bishop.obj" \
  "$data/opensubdiv/catmark_helmet.obj" \
  "$data/libigl-tutorial-data/decimated-knight.off" &
wait

subs="duck truck bunny cages"
for f in draco_sweep.csv draco_summary.csv; do
  first=1
  for s in $subs; do
    if [ $first = 1 ]; then cat "$out/$s/$f"; first=0; else tail -n +2 "$out/$s/$f"; fi
  done > "$out/$f"
done
{
  head -n 2 "$out/duck/draco_summary.md"
  for s in $subs; do tail -n +3 "$out/$s/draco_summary.md"; done
} > "$out/draco_summary.md"
echo "wrote $out/draco_sweep.csv, draco_summary.csv, draco_summary.md and $out/{${subs// /,}}/" >&2
