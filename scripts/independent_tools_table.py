#!/usr/bin/env python3
"""Markdown table of an independent_tools matrix: one row per tool and setting, one column per
asset, each cell the verdict or the bits per recorded cage with the correspondence.

    scripts/independent_tools_table.py [--times] results/formats/independent_tools.tsv [ASSET...]

With ASSET names, only those columns (in that order). --times: each verified cell also gives the
verify's wall / CPU seconds (column "verify s (wall / CPU)")."""
import csv
import sys


def cell(row, times=False):
    text = verdict_cell(row)
    t = row.get("verify s (wall / CPU)") or "-"
    return f"{text} · {t} s" if times and t != "-" else text


def verdict_cell(row):
    verdict, bits, corr, note = row["verdict"], row["bits (per cage)"], row["correspondence"], row["note"]
    if verdict == "pass" and bits not in ("", "-"):
        return f"{bits} ({corr})" + (" — listed as a known miss" if "KNOWN_MISSES" in note else "")
    if verdict == "known-miss":
        if bits in ("", "-"):
            return "known miss (" + note.replace("exit 124 ", "") + ")"
        return f"known miss: {bits} ({corr})"
    if verdict == "refused":
        return "refused (exit 3)"
    if verdict == "rejected":
        return f"not detected: {bits} ({corr})"
    if verdict == "n/a":
        return "n/a"
    if verdict == "pass":
        return "pass"
    return verdict


def main():
    args = sys.argv[1:]
    times = "--times" in args
    args = [a for a in args if a != "--times"]
    if not args:
        sys.exit(__doc__)
    with open(args[0], newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    assets = args[1:] or list(dict.fromkeys(r["asset"] for r in rows))
    keys = list(dict.fromkeys((r["tool"], r["setting"] or "defaults") for r in rows if r["asset"] in assets))
    table = {(r["tool"], r["setting"] or "defaults", r["asset"]): cell(r, times) for r in rows}
    print("| tool | setting | " + " | ".join(assets) + " |")
    print("|---|---|" + "---|" * len(assets))
    for tool, setting in keys:
        print(f"| {tool} | {setting} | " + " | ".join(table.get((tool, setting, a), "") for a in assets) + " |")


if __name__ == "__main__":
    main()
