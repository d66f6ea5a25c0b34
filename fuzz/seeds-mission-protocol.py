#!/usr/bin/env python3
"""Seeds for the ground-station target's mission protocol (in-flight replanning): uploads
that complete, that a station retries, that are refused, downloads, and MAV_CMD_DO_REPOSITION
in COMMAND_LONG and COMMAND_INT, each behind every selector the target reads (who sends,
which frames the mission can place a point in, whether the daemon's check accepts it).
Needs pymavlink (made by tests/pyenv.sh). Run from the repo root:
  .venv/bin/python fuzz/seeds-mission-protocol.py
Writes fuzz/corpus/gcs/seed-mp-*; scripts/fuzz-cmin.sh keeps what adds coverage."""
import os
from pymavlink.dialects.v20 import common as mavlink

mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
US, COMP = 1, 191          # the daemon: system 1 (selector 0b0000xx), component 191
GLOBAL, LOCAL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_FRAME_LOCAL_NED
WP = mavlink.MAV_CMD_NAV_WAYPOINT
LAT, LON = 47.0004, 8.0006  # 44 m north, 45 m east of the target's site

def f(msg):
    return bytes(msg.pack(mav))

def count(n, mtype=0):
    return f(mavlink.MAVLink_mission_count_message(US, COMP, n, mtype))

def item_int(seq, frame, x, y, cmd=WP, mtype=0):
    return f(mavlink.MAVLink_mission_item_int_message(
        US, COMP, seq, frame, cmd, 0, 1, 0, 0, 0, 0, x, y, 5.0, mtype))

def item_float(seq, frame, x, y, cmd=WP):
    return f(mavlink.MAVLink_mission_item_message(
        US, COMP, seq, frame, cmd, 0, 1, 0, 0, 0, 0, x, y, 5.0, 0))

g = lambda seq, **k: item_int(seq, GLOBAL, int(LAT * 1e7), int(LON * 1e7), **k)
sequences = {
    "upload-global": count(1) + g(0),
    "upload-local-float": count(2) + item_float(0, LOCAL, 10.0, 20.0) + item_float(1, LOCAL, 30.0, -40.0),
    "upload-retried": count(2) + g(0) + g(0) + g(2) + g(1),
    "upload-land-refused": count(1) + item_int(0, GLOBAL, int(LAT * 1e7), int(LON * 1e7),
                                               cmd=mavlink.MAV_CMD_NAV_LAND),
    "upload-body-frame": count(1) + item_int(0, mavlink.MAV_FRAME_BODY_NED, 10, 20),
    "upload-not-latlon": count(1) + item_int(0, GLOBAL, 1_000_000_000, 2_000_000_000),
    "counts-refused": count(1, mtype=1) + count(0) + count(60000) + count(1) + count(3),
    "download": f(mavlink.MAVLink_mission_request_list_message(US, COMP, 0))
    + f(mavlink.MAVLink_mission_request_int_message(US, COMP, 0, 0))
    + f(mavlink.MAVLink_mission_request_message(US, COMP, 0, 0))
    + f(mavlink.MAVLink_mission_request_int_message(US, COMP, 1, 0))
    + f(mavlink.MAVLink_mission_ack_message(US, COMP, 0, 0)),
    "reposition": f(mavlink.MAVLink_command_long_message(
        US, COMP, mavlink.MAV_CMD_DO_REPOSITION, 0, -1, 0, 0, 0, LAT, LON, 5.0))
    + f(mavlink.MAVLink_command_int_message(
        US, COMP, GLOBAL, mavlink.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, 0,
        int(LAT * 1e7), int(LON * 1e7), 5.0))
    + f(mavlink.MAVLink_command_int_message(
        US, COMP, LOCAL, mavlink.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, 0, 10, 20, 5.0)),
}
d = os.path.join("fuzz", "corpus", "gcs")
os.makedirs(d, exist_ok=True)
for name, frames in sequences.items():
    # may change, idle; then each of the four frame cases, then the check refusing.
    for sel in (0x01, 0x11, 0x21, 0x31, 0x41):
        with open(os.path.join(d, f"seed-mp-{name}-sel{sel:02x}"), "wb") as out:
            out.write(bytes([sel]) + frames)
