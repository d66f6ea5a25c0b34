#!/usr/bin/env python3
"""A `leeway eval` table.csv as a short markdown table of endings, one line per row: reached
(share of the row's flights), crashes, terrain holds, left area, time limit, lowest pass.

    scripts/rows-table.py results/maunga-whau/table.csv
"""
import csv
import sys


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    rows = list(csv.DictReader(open(sys.argv[1], encoding="utf-8")))
    many = len({r["vehicle"] for r in rows}) > 1
    head = (["vehicle"] if many else []) + ["start", "planning wind", "rule", "reached", "crashes",
                                            "terrain holds", "left area", "time limit", "lowest [m]"]
    print("| " + " | ".join(head) + " |")
    print("|" + " --- |" * len(head))
    for r in rows:
        n = int(r["flights"])
        cells = ([r["vehicle"]] if many else []) + [
            r["start"], r["planning_wind"], r["rule"],
            "%d %%" % round(100 * int(r["reached"]) / n) if n else "-",
            r["crash"], r.get("terrain_hold", "0"), r["left_area"], r["time_limit"],
            "%.2f" % float(r["min_agl_m_min"]),
        ]
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
