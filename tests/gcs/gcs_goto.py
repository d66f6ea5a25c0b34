#!/usr/bin/env python3
"""An operator's new destination to a flying leeway daemon (`leeway fly`), sent byte for byte
as the operator's tool sends it to the VEHICLE (not to the daemon's component 191).

Run with MAVLINK20=1. Every wait is bounded. Prints one JSON object on stdout; exit status 0
when every check passed, 1 with the failed check named otherwise.

  gcs_goto.py --port PORT --tool TOOL --lat LAT --lon LON [--after S] [--timeout S]

TOOL is one of:
- `mavproxy-wp`: MAVProxy's `wp load` of a two-line QGC WPL file (home, then the waypoint in
  MAV_FRAME_GLOBAL_RELATIVE_ALT): source 255/230 (its defaults, MAVProxy/mavproxy.py),
  MISSION_COUNT to target_component 0 (its default), then each MISSION_ITEM_INT as
  `wp_to_mission_item_int` makes it (x, y = int(value * 1e7), MAVProxy/modules/lib/
  mission_item_protocol.py) on the daemon's MISSION_REQUEST_INT;
- `qgc-upload`: QGroundControl's mission upload to an ArduPilot vehicle: source 255/190,
  MISSION_COUNT and items to MAV_COMP_ID_AUTOPILOT1 (1), home as item 0, item 0 `current`,
  x, y = param * 1e7 (src/MissionManager/PlanManager.cc);
- `qgc-goto`: QGroundControl's map "Go to location" on ArduPilot: COMMAND_INT
  MAV_CMD_DO_REPOSITION to component 1, MAV_FRAME_GLOBAL, param1 -1, param2
  MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, param3 0, param4 NaN, z the vehicle's altitude AMSL
  (src/FirmwarePlugin/APM/APMFirmwarePlugin.cc, guidedModeGotoLocation).

Checks, in order: the vehicle's and the daemon's heartbeats; MISSION_START (to 191)
accepted; the first decision; `--after` seconds of vehicle time more (the new destination
arrives mid-action); the exchange answered as a vehicle answers it (MISSION_REQUEST_INT for
every item and MISSION_ACK ACCEPTED, or COMMAND_ACK ACCEPTED); the `replanned:` STATUSTEXT;
`lw_goal_x`, `lw_goal_y`; the first decision after it. Reports the vehicle times (ms, the
time_boot_ms of the newest vehicle message seen when the command went, of the replan's
values, of the first decision of the new plan, whose setpoint goes out at the same instant).
"""
import argparse
import json
import math
import os
import sys
import time

if os.environ.get("MAVLINK20") != "1":
    print(json.dumps({"ok": False, "failed": "MAVLINK20=1 is not set"}))
    sys.exit(1)

from pymavlink import mavutil  # noqa: E402

from gcs_daemon import COMPANION, CheckFailed, check, heartbeat  # noqa: E402

mavlink = mavutil.mavlink
VEHICLE = 1
SOURCES = {"mavproxy-wp": (255, 230), "qgc-upload": (255, 190), "qgc-goto": (255, 190)}
STAMPED = ("ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT")


class Operator:
    """The station: it remembers the vehicle's newest time_boot_ms, texts and values."""

    def __init__(self, port, source):
        self.conn = mavutil.mavlink_connection(
            "udpout:127.0.0.1:%d" % port, source_system=source[0], source_component=source[1]
        )
        self.last_hb = 0.0
        self.vehicle_ms = None
        self.alt_amsl = None
        self.texts = []
        self.values = []

    def wait(self, pred, secs):
        deadline = time.monotonic() + secs
        while time.monotonic() < deadline:
            if time.monotonic() - self.last_hb > 0.5:
                heartbeat(self.conn)
                self.last_hb = time.monotonic()
            m = self.conn.recv_match(blocking=True, timeout=0.2)
            if m is None:
                continue
            t = m.get_type()
            if t in STAMPED and m.get_srcComponent() == VEHICLE:
                self.vehicle_ms = m.time_boot_ms
                if t == "GLOBAL_POSITION_INT":
                    self.alt_amsl = m.alt / 1000.0
            elif t == "STATUSTEXT":
                self.texts.append(m.text)
            elif t == "NAMED_VALUE_FLOAT":
                self.values.append((m.name, m.time_boot_ms, m.value))
            if pred(m):
                return m
        return None


def upload(op, items, target_component, timeout):
    """The mission upload as the tool does it: MISSION_COUNT, then each requested item."""
    conn = op.conn
    conn.mav.mission_count_send(1, target_component, len(items), mavlink.MAV_MISSION_TYPE_MISSION)
    for _ in items:
        req = op.wait(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK"), timeout)
        check(req is not None and req.get_type() == "MISSION_REQUEST_INT", "MISSION_REQUEST_INT")
        check(req.get_srcComponent() == COMPANION, "the daemon answers the upload")
        it = items[req.seq]
        conn.mav.mission_item_int_send(
            1, target_component, req.seq, it["frame"], mavlink.MAV_CMD_NAV_WAYPOINT,
            it["current"], 1, 0, 0, 0, 0, it["x"], it["y"], it["z"],
            mavlink.MAV_MISSION_TYPE_MISSION,
        )
    ack = op.wait(lambda m: m.get_type() == "MISSION_ACK", timeout)
    check(ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED, "MISSION_ACK ACCEPTED")


def exchange(op, a):
    lat, lon = int(a.lat * 1.0e7), int(a.lon * 1.0e7)
    home = {"frame": mavlink.MAV_FRAME_GLOBAL, "x": int(a.home_lat * 1.0e7),
            "y": int(a.home_lon * 1.0e7), "z": 0.0}
    wp = {"frame": mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, "x": lat, "y": lon, "z": 5.0}
    if a.tool == "mavproxy-wp":
        # A QGC WPL 110 file: "0 1 0 16 ..." (home, current 1), "1 0 3 16 ..." (the point).
        upload(op, [dict(home, current=1), dict(wp, current=0)], 0, a.timeout)
    elif a.tool == "qgc-upload":
        upload(op, [dict(home, current=1), dict(wp, current=0)], VEHICLE, a.timeout)
    else:
        op.conn.mav.command_int_send(
            1, VEHICLE, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_DO_REPOSITION, 0, 0,
            -1.0, mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0.0, math.nan,
            lat, lon, op.alt_amsl if op.alt_amsl is not None else 0.0,
        )
        ack = op.wait(lambda m: m.get_type() == "COMMAND_ACK"
                      and m.command == mavlink.MAV_CMD_DO_REPOSITION, a.timeout)
        check(ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
              and ack.get_srcComponent() == COMPANION, "COMMAND_ACK ACCEPTED from the daemon")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--tool", choices=sorted(SOURCES), required=True)
    ap.add_argument("--lat", type=float, required=True)
    ap.add_argument("--lon", type=float, required=True)
    ap.add_argument("--home-lat", type=float, default=35.0)
    ap.add_argument("--home-lon", type=float, default=136.0)
    ap.add_argument("--after", type=float, default=5.0)
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()
    out = {"ok": False, "tool": a.tool}
    op = Operator(a.port, SOURCES[a.tool])
    try:
        check(op.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == COMPANION,
                      a.timeout) is not None, "the daemon's heartbeat")
        check(op.wait(lambda m: m.get_type() == "GLOBAL_POSITION_INT", a.timeout) is not None,
              "the vehicle's position")
        start = None
        for _ in range(10):
            op.conn.mav.command_long_send(1, COMPANION, mavlink.MAV_CMD_MISSION_START,
                                          0, 0, 0, 0, 0, 0, 0, 0)
            start = op.wait(lambda m: m.get_type() == "COMMAND_ACK"
                            and m.command == mavlink.MAV_CMD_MISSION_START, 2.0)
            if start is not None and start.result == mavlink.MAV_RESULT_ACCEPTED:
                break
        check(start is not None and start.result == mavlink.MAV_RESULT_ACCEPTED,
              "MISSION_START accepted")
        first = op.wait(lambda m: m.get_type() == "NAMED_VALUE_FLOAT" and m.name == "lw_action",
                        a.timeout)
        check(first is not None, "the first decision")
        until = first.time_boot_ms + a.after * 1000.0
        check(op.wait(lambda m: op.vehicle_ms is not None and op.vehicle_ms >= until,
                      a.timeout) is not None, "mid-action")
        out["t_command_ms"] = op.vehicle_ms
        exchange(op, a)
        got = op.wait(lambda m: m.get_type() == "STATUSTEXT" and m.text.startswith("replanned:"),
                      a.timeout)
        check(got is not None, "the replanned: STATUSTEXT")
        # The replan's values follow its text.
        op.wait(lambda m: m.get_type() == "NAMED_VALUE_FLOAT" and m.name == "lw_rp_ms", 5.0)
        rp = [v for v in op.values if v[0] == "lw_rp_ms"]
        check(rp, "lw_rp_ms")
        out["t_switch_ms"] = rp[-1][1]
        out["solve_ms"] = rp[-1][2]
        decision = op.wait(lambda m: m.get_type() == "NAMED_VALUE_FLOAT" and m.name == "lw_action"
                           and m.time_boot_ms >= out["t_switch_ms"], a.timeout)
        check(decision is not None, "a decision of the new plan")
        out["t_first_decision_ms"] = decision.time_boot_ms
        out["latency_ms"] = decision.time_boot_ms - out["t_command_ms"]
        goal = {}
        op.wait(lambda m: (m.get_type() == "NAMED_VALUE_FLOAT" and m.name.startswith("lw_goal_")
                           and goal.update({m.name: m.value}) is None and len(goal) == 2), 5.0)
        check(len(goal) == 2, "lw_goal_x, lw_goal_y")
        out["goal"] = [goal["lw_goal_x"], goal["lw_goal_y"]]
        out["ok"] = True
    except CheckFailed as e:
        out["failed"] = str(e)
    out["texts"] = op.texts
    print(json.dumps(out))
    sys.exit(0 if out["ok"] else 1)


if __name__ == "__main__":
    main()
