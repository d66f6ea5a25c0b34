#!/usr/bin/env python3
"""Before and after, row by row: two `leeway eval` flights.csv files side by side.

    scripts/compare-flights.py BEFORE.csv AFTER.csv [--git REV:PATH for BEFORE]

Prints a markdown table, one line per (vehicle, start, planning wind, rule): flights, goals,
crashes, terrain holds (an ending the terrain guard added), left area and time limit, before
→ after, and the lowest pass above ground; then the totals. Plain python3, no packages.
"""
import csv
import io
import subprocess
import sys
from collections import OrderedDict


def rows(arg):
    if arg.startswith("git:"):
        text = subprocess.run(["git", "show", arg[4:]], check=True, capture_output=True, text=True).stdout
    else:
        text = open(arg, encoding="utf-8").read()
    return list(csv.DictReader(io.StringIO(text)))


def tally(flights):
    out = OrderedDict()
    for f in flights:
        key = (f["vehicle"], f["start"], f["planning_wind"], f["rule"])
        t = out.setdefault(key, {"n": 0, "goal": 0, "crash": 0, "terrain hold": 0, "left area": 0, "time limit": 0, "min": float("inf")})
        t["n"] += 1
        e = f["ending"]
        t[e] = t.get(e, 0) + 1
        t["min"] = min(t["min"], float(f["min_agl_m"]))
    return out


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    before, after = tally(rows(sys.argv[1])), tally(rows(sys.argv[2]))
    cols = ["goal", "crash", "terrain hold", "left area", "time limit"]
    vehicles = {k[0] for k in after}
    head = (["vehicle"] if len(vehicles) > 1 else []) + ["start", "planning wind", "rule", "flights"]
    print("| " + " | ".join(head + [c + "s" if c != "time limit" else "time limits" for c in cols] + ["lowest [m]"]) + " |")
    print("|" + " --- |" * (len(head) + len(cols) + 1))
    total_b = {c: 0 for c in cols}
    total_a = {c: 0 for c in cols}
    for key, a in after.items():
        b = before.get(key)
        cells = ([key[0]] if len(vehicles) > 1 else []) + [key[1], key[2], key[3], str(a["n"])]
        for c in cols:
            total_a[c] += a.get(c, 0)
            if b is None:
                cells.append(str(a.get(c, 0)))
            else:
                total_b[c] += b.get(c, 0)
                cells.append("%d → %d" % (b.get(c, 0), a.get(c, 0)))
        cells.append(("%.2f → %.2f" % (b["min"], a["min"])) if b else "%.2f" % a["min"])
        print("| " + " | ".join(cells) + " |")
    n = sum(a["n"] for a in after.values())
    line = ", ".join("%s %d → %d" % (c, total_b[c], total_a[c]) for c in cols)
    print("\nTotals over %d flights: %s." % (n, line))


if __name__ == "__main__":
    main()
