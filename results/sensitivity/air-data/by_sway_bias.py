#!/usr/bin/env python3
"""Flights reaching the goal split by the sway bias the SITL drew (results/sensitivity/air-data/
README.md, "What bounds it"): per vehicle variant, start and rule, the share reaching the goal
among flights with |sway bias| below THRESHOLD m/s and among those above (default 0.08: where the
flight controller's yaw-rate loop runs out of range, sitl/examples/yaw_hold_air_data.rs).
Needs a calibrating mode's flights.jsonl (the drawn bias is recorded with the estimate).
Usage: by_sway_bias.py DIR/flights.jsonl [THRESHOLD] > DIR/by-sway-bias.md"""
import json
import sys
from collections import defaultdict

threshold = float(sys.argv[2]) if len(sys.argv) > 2 else 0.08
rows = defaultdict(lambda: [[0, 0], [0, 0]])
for line in open(sys.argv[1], encoding="utf-8"):
    f = json.loads(line)
    a = f["flown"].get("air_data")
    if a is None:
        continue
    side = rows[(f["vehicle"], f["start"], f["rule"])][abs(a["true_bias_mps"][1]) >= threshold]
    side[0] += f["flown"]["ending"] == "goal"
    side[1] += 1


def share(s):
    return f"{s[0]}/{s[1]} ({100 * s[0] / s[1]:.0f} %)" if s[1] else "-"


print(f"| vehicle | start | rule | reached, \\|sway bias\\| < {threshold} m/s | reached, \\|sway bias\\| ≥ {threshold} m/s |")
print("| --- | --- | --- | --- | --- |")
for (veh, start, rule), (low, high) in sorted(rows.items()):
    print(f"| {veh} | {start} | {rule} | {share(low)} | {share(high)} |")
