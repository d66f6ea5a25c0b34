#!/usr/bin/env python3
"""Combine the per-truth `leeway eval` runs of results/replanning/run.sh into one Markdown table:
per (truth wind, start), the fixed and the learning flights of the same seeds side by side,
and the paired outcome (seeds where only one of the two reached the goal)."""
import csv
import math
import pathlib
import re
import sys


def truth_of(run):
    m = re.search(r"truth \(actual\) wind: `([^`]*)`", (run / "table.md").read_text())
    return m.group(1) if m else run.name


def main(root):
    root = pathlib.Path(root)
    order = []
    for run in sorted(root.iterdir()):
        if (run / "flights.csv").is_file():
            order.append(run)

    def key(run):
        t = truth_of(run)
        kind = 0 if t.startswith("analytic") else 1
        nums = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", t.replace("paper-hills-cfd", ""))]
        return (kind, nums)

    order.sort(key=key)
    print("| truth wind | start | fixed: reached (crashes) | learning: reached (crashes) | "
          "only fixed / only learning reached | replans flown per learning flight | learned wind (speed m/s @ towards °, ± 1σ m/s) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    totals = {"fixed": [0, 0, 0], "learning": [0, 0, 0], "only": [0, 0]}
    for run in order:
        truth = truth_of(run)
        rows = list(csv.DictReader(open(run / "flights.csv")))
        for start in sorted({r["start"] for r in rows}):
            fixed = {r["seed"]: r for r in rows if r["start"] == start and "learning" not in r["rule"]}
            learn = {r["seed"]: r for r in rows if r["start"] == start and "learning" in r["rule"]}
            n = len(fixed)
            fr = sum(r["ending"] == "goal" for r in fixed.values())
            fc = sum(r["ending"] == "crash" for r in fixed.values())
            lr = sum(r["ending"] == "goal" for r in learn.values())
            lc = sum(r["ending"] == "crash" for r in learn.values())
            only_f = sum(fixed[s]["ending"] == "goal" and learn[s]["ending"] != "goal" for s in fixed)
            only_l = sum(fixed[s]["ending"] != "goal" and learn[s]["ending"] == "goal" for s in fixed)
            replans = [int(r["replans"]) for r in learn.values()]
            got = [r for r in learn.values() if r["learned_speed_mps"]]
            if got:
                sp = sum(float(r["learned_speed_mps"]) for r in got) / len(got)
                # Mean direction on the circle.
                sx = sum(math.cos(math.radians(float(r["learned_towards_deg"]))) for r in got)
                sy = sum(math.sin(math.radians(float(r["learned_towards_deg"]))) for r in got)
                d = math.degrees(math.atan2(sy, sx))
                se = sum(float(r["learned_se_mps"]) for r in got) / len(got)
                learned = f"{sp:.2f} @ {d:.0f}, ± {se:.2f} ({len(got)} of {len(learn)} flights)"
            else:
                learned = f"none (0 of {len(learn)} flights)"
            mean_replans = sum(replans) / max(len(replans), 1)
            print(f"| `{truth}` | {start} | {fr}/{n} ({fc}) | {lr}/{n} ({lc}) | {only_f} / {only_l} | "
                  f"{mean_replans:.2f} | {learned} |")
            for k, (a, b) in (("fixed", (fr, fc)), ("learning", (lr, lc))):
                totals[k][0] += a
                totals[k][1] += b
                totals[k][2] += n
            totals["only"][0] += only_f
            totals["only"][1] += only_l
    f, l, o = totals["fixed"], totals["learning"], totals["only"]
    print(f"| **all** | | {f[0]}/{f[2]} ({f[1]}) | {l[0]}/{l[2]} ({l[1]}) | {o[0]} / {o[1]} | | |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results/replanning/runs")
