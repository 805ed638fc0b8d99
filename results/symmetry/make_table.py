#!/usr/bin/env python3
"""Tables for the symmetrisation attack and the symmetry-aware layout from a `cagemark bench` run.

    results/symmetry/run.sh              # runs the bench (see there) and this script
    make_table.py BENCH_DIR [CHECK_CSV [REFERENCE_CSV]] > symmetry.md

BENCH_DIR holds robustness.csv / distortion.csv of `cagemark bench`; CHECK_CSV (a bench of the
asymmetric cage with the earlier table's trials) is compared row by row with REFERENCE_CSV
(default results/robustness/robustness.csv).
"""
import csv
import sys

PAPER, DEFAULT, INV = "lff+conv", "lff+conv+spread+affine", "auto+affine"
NAMES = {PAPER: "paper", DEFAULT: "spectral", INV: "symmetry-aware (auto, the default)"}


def load(path):
    return list(csv.DictReader(open(path)))


def main():
    bench = sys.argv[1]
    rows = load(bench + "/robustness.csv")
    dist = {(d["cage"], d["variant"]): d for d in load(bench + "/distortion.csv")}
    cages = []
    for r in rows:
        if r["cage"] not in cages:
            cages.append(r["cage"])
    trials = rows[0]["trials"]
    print("# Symmetrisation: bits against distortion\n")
    print(f"`cagemark bench` ({trials} trials per cell, 32-bit messages, α = 0.005). Attack "
          "`symmetrise E`: uniform noise ±E·side on every coordinate, then the average over the "
          "cage's whole symmetry group (found on the unmarked cage, per-vertex tolerance 1 % of "
          "the side: the strongest such attacker). Cells: mean / minimum bits recovered, share "
          "detected (p < 1e-6), and the attacked copy's RMS vertex distance from the original "
          "(fraction of the bbox side) against the marked copy's own.\n")
    print("| cage | E | " + " | ".join(NAMES[v] for v in (PAPER, DEFAULT, INV)) + " |")
    print("|---|---|---|---|---|")
    for c in cages:
        for r in rows:
            if r["cage"] != c or r["attack"] != "symmetrise" or r["variant"] != PAPER:
                continue
            cells = []
            for v in (PAPER, DEFAULT, INV):
                x = next(q for q in rows if q["cage"] == c and q["attack"] == "symmetrise" and
                         q["strength"] == r["strength"] and q["variant"] == v)
                cells.append(f"{float(x['mean_bits']):.1f} / {float(x['min_bits']):.0f}, "
                             f"{100 * float(x['detected_fraction']):.0f} %, "
                             f"{float(x['attack_rms']):.4f} vs {float(x['mark_rms']):.4f}")
            print(f"| {c} | {r['strength']} | " + " | ".join(cells) + " |")
    print("\nLimit-surface L2 distortion of each layout (level 3, fraction of the bbox side; "
          "coefficients = per axis, or invariant carriers):\n")
    print("| cage | " + " | ".join(NAMES[v] for v in (PAPER, DEFAULT, INV)) + " |")
    print("|---|---|---|---|")
    for c in cages:
        print(f"| {c} | " + " | ".join(
            f"{float(dist[(c, v)]['l2']):.5f} ({dist[(c, v)]['coefficients']})" for v in (PAPER, DEFAULT, INV)) + " |")
    print("\n# The other attacks: symmetry-aware against spectral\n")
    print("Mean correlation (%), spectral / symmetry-aware (auto, the default), at each attack's two strongest levels.\n")
    print("| cage | " + " | ".join(["noise 0.025", "noise 0.03", "noise-sym 0.0125", "noise-sym 0.015",
                                     "scale 0.25", "scale 0.3", "quantize 5", "quantize 4"]) + " |")
    print("|---|---|---|---|---|---|---|---|---|")
    levels = [("noise", "0.025"), ("noise", "0.03"), ("noise-sym", "0.0125"), ("noise-sym", "0.015"),
              ("scale", "0.25"), ("scale", "0.3"), ("quantize", "5"), ("quantize", "4")]
    for c in cages:
        cells = []
        for a, s in levels:
            get = lambda v: next(float(q["mean_correlation"]) for q in rows if q["cage"] == c and q["attack"] == a
                                 and q["strength"] == s and q["variant"] == v)
            cells.append(f"{get(DEFAULT):.1f} / {get(INV):.1f}")
        print(f"| {c} | " + " | ".join(cells) + " |")
    if len(sys.argv) < 3:
        return
    check = load(sys.argv[2])
    ref = load(sys.argv[3] if len(sys.argv) > 3 else "results/robustness/robustness.csv")
    idx = {(q["cage"], q["attack"], q["strength"], q["variant"]): q for q in ref}
    worst, n, where = 0.0, 0, "-"
    for r in check:
        q = idx.get((r["cage"], r["attack"], r["strength"], r["variant"]))
        if q is None:
            continue
        n += 1
        d = abs(float(q["mean_correlation"]) - float(r["mean_correlation"]))
        if d > worst:
            worst, where = d, f"{r['cage']} {r['attack']} {r['strength']} {r['variant']}"
    trials = check[0]["trials"] if check else "?"
    print(f"\n# The asymmetric cage against the earlier table\n")
    print(f"`{sys.argv[2]}` ({trials} trials, attacks noise, noise-sym, scale, quantize) against the "
          f"earlier table: {n} rows compared, largest difference of mean correlation {worst:.2f} "
          f"points ({where}).")

if __name__ == "__main__":
    main()
