#!/usr/bin/env python3
"""Compares two `cagemark bench` robustness.csv files cell by cell (same cages, attacks,
strengths, variants, trials and seed; different keyed tables) and summarises whether the
detection rate and the bit error rate agree within sampling noise.

Usage: compare_robustness.py OLD.csv NEW.csv > summary.md
Made for record format 2 (salt = digest of the original, message-bound mask): the trials
differ individually, the distributions must not.
"""
import csv
import math
import sys


def load(path):
    rows = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            rows[(r["cage"], r["attack"], r["strength"], r["variant"])] = r
    return rows


def main():
    old, new = load(sys.argv[1]), load(sys.argv[2])
    keys = sorted(set(old) & set(new))
    print(f"cells compared: {len(keys)} (old only: {len(set(old) - set(new))}, new only: {len(set(new) - set(old))})\n")
    print("| cage | attack | strength | variant | trials | detected old / new | mean BER old / new | z (detected) |")
    print("|---|---|---|---|---:|---:|---:|---:|")
    worst = 0.0
    differing = 0
    total_old = total_new = total_n = 0
    for k in keys:
        o, n = old[k], new[k]
        t = int(o["trials"])
        do, dn = float(o["detected_fraction"]), float(n["detected_fraction"])
        bo, bn = float(o["mean_ber"]), float(n["mean_ber"])
        total_old += do * t
        total_new += dn * t
        total_n += t
        p = (do + dn) / 2
        se = math.sqrt(max(p * (1 - p), 1e-12) * 2 / t)
        z = (dn - do) / se if se > 0 else 0.0
        worst = max(worst, abs(z))
        if do != dn or bo != bn:
            differing += 1
            print(f"| {k[0]} | {k[1]} | {k[2]} | {k[3]} | {t} | {do:.3f} / {dn:.3f} | {bo:.4f} / {bn:.4f} | {z:+.2f} |")
    print(f"\n{len(keys) - differing} of {len(keys)} cells identical (detected fraction and mean BER); "
          f"the others are listed above.")
    print(f"Detections over all cells: old {total_old:.0f} / {total_n}, new {total_new:.0f} / {total_n}.")
    print(f"Largest |z| of a two-proportion test on the detected fraction: {worst:.2f} "
          f"(over {len(keys)} cells, |z| < 3 is within sampling noise).")


if __name__ == "__main__":
    main()
