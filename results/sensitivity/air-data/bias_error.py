#!/usr/bin/env python3
"""The air-data calibration's estimate at the end of each flight against the bias the SITL drew
(results/sensitivity/air-data/README.md): per vehicle variant, start and rule, the RMS error of
the estimated surge and sway bias, the RMS of the drawn bias (the error of not calibrating),
the stated 1-sigma, how many flights ended with the bias identified, and (flights with the
calibration manoeuvre) when it handed over to the mission, mean and largest.
Usage: bias_error.py DIR/flights.jsonl > DIR/bias-error.md"""
import json
import math
import sys
from collections import defaultdict

rows = defaultdict(list)
for line in open(sys.argv[1], encoding="utf-8"):
    f = json.loads(line)
    a = f["flown"].get("air_data")
    if a is None:
        continue
    rows[(f["vehicle"], f["start"], f["rule"])].append((a, f["flown"]["ending"]))


def rms(v):
    return math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")


print("| vehicle | start | rule | flights | surge error RMS [m/s] | sway error RMS [m/s] | drawn bias RMS [m/s] | stated 1-σ (mean) [m/s] | error within 2 σ | identified | manoeuvre ended, mean / max [s] |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for (veh, start, rule), fl in sorted(rows.items()):
    ex = [a["bias_mps"][0] - a["true_bias_mps"][0] for a, _ in fl]
    ey = [a["bias_mps"][1] - a["true_bias_mps"][1] for a, _ in fl]
    drawn = [c for a, _ in fl for c in a["true_bias_mps"]]
    sd = [max(a["bias_sd_mps"]) for a, _ in fl]
    within = sum(
        abs(a["bias_mps"][i] - a["true_bias_mps"][i]) < 2 * a["bias_sd_mps"][i]
        for a, _ in fl
        for i in range(2)
    )
    ident = sum(a["identified"] for a, _ in fl)
    ended = [a["calibrated_s"] for a, _ in fl if a.get("calibrated_s") is not None]
    handed = f"{sum(ended) / len(ended):.0f} / {max(ended):.0f}" if ended else "-"
    print(f"| {veh} | {start} | {rule} | {len(fl)} | {rms(ex):.3f} | {rms(ey):.3f} | {rms(drawn):.3f} | "
          f"{sum(sd) / len(sd):.3f} | {within}/{2 * len(fl)} | {ident}/{len(fl)} | {handed} |")
