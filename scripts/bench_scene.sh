#!/usr/bin/env bash
# Scene and level-of-detail measurements of `verify` (docs/scenes.md):
#   scripts/bench_scene.sh BUILD_DIR [OUT_ROOT]
# Runs bench_scene (truck and engine: median of 3; scene30: 1 run each, the 110k-triangle
# suspects are the slow ones), writing OUT_ROOT/scene/scene_{truck,scene30,engine}.csv and
# scene.md (default OUT_ROOT: results), then scripts/bench_lod.sh into OUT_ROOT/lod. SKIP_LOD=1:
# the scene benches only. Times are wall clock AND process CPU (user + system, all threads), with
# the 1-minute load average: on a shared machine the CPU time is the figure to compare.
set -euo pipefail
build=${1:?usage: $0 BUILD_DIR [OUT_ROOT]}
out=${2:-results}
mkdir -p "$out/scene"
"$build/bench/bench_scene" --only truck --repeat 3 --jobs 2 --out "$out/scene"
"$build/bench/bench_scene" --only scene30 --repeat 1 --jobs 2 --out "$out/scene"
"$build/bench/bench_scene" --only engine --repeat 3 --jobs 2 --out "$out/scene"
python3 - "$out" <<'PY'
import csv, os, sys
out = sys.argv[1]
with open(f"{out}/scene/scene.md", "w") as f:
    f.write(f"Made by `scripts/bench_scene.sh` (bench_scene --jobs 2; truck and engine: median of 3, scene30: 1 run) "
            f"on {os.cpu_count()} cores shared with other work (1-minute load in column `load`); "
            "`CPU s` = user + system time of all threads. Suspects and history: README.md.\n\n")
    f.write("| asset | suspect | meshes | triangles | detected | cages detected | cages with every bit | min bits | wall s | CPU s | load | correspondences |\n")
    f.write("|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    for name in ("truck", "scene30", "engine"):
        for r in csv.DictReader(open(f"{out}/scene/scene_{name}.csv")):
            f.write(f"| {r['asset']} | {r['suspect']} | {r['meshes']} | {r['triangles']} | {'yes' if r['detected'] == '1' else 'no'} | "
                    f"{r['cages_detected']}/{r['cages']} | {r['cages_all_bits']} | {r['min_bits']} | {float(r['median_s']):.1f} | "
                    f"{float(r['median_cpu_s']):.1f} | {r['load1']} | {r['correspondences']} |\n")
PY
echo "wrote $out/scene/scene.md"
# Levels of detail: scripts/bench_lod.sh's run and tables.
[ -n "${SKIP_LOD:-}" ] || "$(dirname "$0")/bench_lod.sh" "$build" "$out/lod"
