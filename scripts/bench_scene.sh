#!/usr/bin/env bash
# Scene and level-of-detail measurements of `verify` (docs/scenes.md):
#   scripts/bench_scene.sh BUILD_DIR [OUT_ROOT]
# Runs bench_scene (truck and engine: median of 3; scene30: 1 run each, the 110k-triangle
# suspects are the slow ones) and bench_lod, writing OUT_ROOT/scene/scene_{truck,scene30,engine}.csv
# and OUT_ROOT/lod/lod.csv (default OUT_ROOT: results), then Markdown tables next to them
# (scene.md, lod.md). SKIP_LOD=1: the scene benches only. Times are wall clock AND process CPU (user + system, all threads), with the 1-minute
# load average: on a shared machine the CPU time is the figure to compare.
set -euo pipefail
build=${1:?usage: $0 BUILD_DIR [OUT_ROOT]}
out=${2:-results}
mkdir -p "$out/scene" "$out/lod"
"$build/bench/bench_scene" --only truck --repeat 3 --jobs 2 --out "$out/scene"
"$build/bench/bench_scene" --only scene30 --repeat 1 --jobs 2 --out "$out/scene"
"$build/bench/bench_scene" --only engine --repeat 3 --jobs 2 --out "$out/scene"
[ -n "${SKIP_LOD:-}" ] || "$build/bench/bench_lod" --jobs 2 --out "$out/lod"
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
if os.environ.get("SKIP_LOD"):
    sys.exit(0)
rows = list(csv.DictReader(open(f"{out}/lod/lod.csv")))
ratios = sorted({r["ratio"] for r in rows}, key=float, reverse=True)
with open(f"{out}/lod/lod.md", "w") as f:
    f.write("| asset | simplifier | " + " | ".join(f"{float(x):.0%}" for x in ratios) + " |\n")
    f.write("|---|---|" + "---|" * len(ratios) + "\n")
    seen = []
    for r in rows:
        if (r["asset"], r["simplifier"]) not in seen:
            seen.append((r["asset"], r["simplifier"]))
    for a, s in seen:
        cells = []
        for x in ratios:
            m = [r for r in rows if r["asset"] == a and r["simplifier"] == s and r["ratio"] == x]
            if not m:
                cells.append("-")
            elif m[0]["bits"] == "unreadable":
                cells.append("unreadable")
            else:
                cells.append(m[0]["bits"] + (" ✓" if m[0]["detected"] == "1" else " ✗"))
        f.write(f"| {a} | {s} | " + " | ".join(cells) + " |\n")
PY
echo "wrote $out/scene/scene.md$([ -n "${SKIP_LOD:-}" ] || echo " and $out/lod/lod.md")"
