#!/usr/bin/env bash
# Levels of detail made in-process (bench/bench_lod.cpp: meshoptimizer, OpenMesh's quadric
# decimater, quadric placement) at 90/75/50/25 %, verified (results/lod/README.md):
#   scripts/bench_lod.sh BUILD_DIR [OUT_DIR]
# Writes OUT_DIR/lod.csv (marked copies) and OUT_DIR/lod_unmarked.csv (the unmarked originals
# simplified the same way), then lod.md with both tables (default OUT_DIR results/lod; about
# 3 minutes on 2 cores). The real tools' table is scripts/lod_tools.sh's.
set -euo pipefail
build=${1:?usage: $0 BUILD_DIR [OUT_DIR]}
out=${2:-results/lod}
mkdir -p "$out"
"$build/bench/bench_lod" --jobs 2 --out "$out"
python3 - "$out" <<'PY'
import csv, sys
out = sys.argv[1]
def table(f, path, mark):
    rows = list(csv.DictReader(open(path)))
    ratios = sorted({r["ratio"] for r in rows}, key=float, reverse=True)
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
with open(f"{out}/lod.md", "w") as f:
    f.write("Marked copies (bits per recorded cage; ✓ detected at the 1e-6 threshold):\n\n")
    table(f, f"{out}/lod.csv", True)
    f.write("\nUnmarked originals simplified the same way (✗ = not detected, as required):\n\n")
    table(f, f"{out}/lod_unmarked.csv", False)
PY
echo "wrote $out/lod.csv, $out/lod_unmarked.csv and $out/lod.md"
