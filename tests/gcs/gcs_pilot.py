#!/usr/bin/env python3
"""A pymavlink ground station on the daemon's ROUTED link that takes the vehicle over, as a
safety pilot's ground station would: the daemon must let go at once and for good.

Run with MAVLINK20=1. Every wait is bounded. Prints one JSON object on stdout; exit status 0
when every check passed, 1 with the failed check named otherwise.

  gcs_pilot.py takeover --port PORT [--watch S] [--timeout S]

Checks, in order: the vehicle's and the daemon's heartbeats; MISSION_START accepted; the
"flying" STATUSTEXT and lw_phase 2 (flying); a decision; DO_SET_MODE LOITER (custom mode 3)
sent to the flight controller THROUGH the daemon, accepted by the vehicle; the daemon's
"pilot override: mode changed to 3" STATUSTEXT at severity WARNING and lw_phase 5; then, for
--watch seconds of VEHICLE time (LOCAL_POSITION_NED.time_boot_ms), every vehicle heartbeat
shows LOITER and no decision is published; resume (MAV_CMD_DO_PAUSE_CONTINUE 1 to component
191) accepted; "flying" again with the vehicle back in VELOCITY (custom mode 2).
"""
import argparse
import math
import time

from gcs_daemon import COMPANION, Station, check, connect, mavlink, report

VEHICLE = 1
LOITER = 3
VELOCITY = 2
PHASE_FLYING = 2
PHASE_PILOT_OVERRIDE = 5


def is_phase(code):
    return lambda m: m.name == "lw_phase" and m.get_srcComponent() == COMPANION and m.value == code


def command(st, target, cmd, params, timeout=2.0, tries=10):
    """Send COMMAND_LONG `cmd` to (1, target) until an ACK for it; returns its result."""
    for _ in range(tries):
        st.conn.mav.command_long_send(1, target, cmd, 0, *params)
        a = st.wait(["COMMAND_ACK"], timeout, lambda m: m.command == cmd)
        if a is not None:
            return a.result
    return None


def takeover(args):
    st = Station(connect(args.port))
    out = {}
    check(st.wait(["HEARTBEAT"], 20, lambda m: m.get_srcComponent() == COMPANION) is not None,
          "daemon heartbeat")
    check(st.wait(["HEARTBEAT"], 20, lambda m: m.type == mavlink.MAV_TYPE_AIRSHIP) is not None,
          "vehicle heartbeat through the daemon")
    check(st.wait(["LOCAL_POSITION_NED"], 20) is not None, "telemetry")
    r = command(st, COMPANION, mavlink.MAV_CMD_MISSION_START, [0] * 7)
    check(r == mavlink.MAV_RESULT_ACCEPTED, "MISSION_START accepted, got %r" % r)
    check(st.wait(["STATUSTEXT"], args.timeout, lambda m: m.text == "flying") is not None,
          "flying")
    check(st.wait(["NAMED_VALUE_FLOAT"], 10, is_phase(PHASE_FLYING)) is not None, "lw_phase 2")
    check(st.wait(["NAMED_VALUE_FLOAT"], args.timeout, lambda m: m.name == "lw_action")
          is not None, "a decision")

    # The pilot's ground station switches to LOITER, through the daemon.
    r = command(st, VEHICLE, mavlink.MAV_CMD_DO_SET_MODE,
                [mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, LOITER, 0, 0, 0, 0, 0])
    check(r == mavlink.MAV_RESULT_ACCEPTED, "the vehicle accepted LOITER, got %r" % r)
    ov = st.wait(["STATUSTEXT"], 20,
                 lambda m: m.get_srcComponent() == COMPANION and m.text.startswith("pilot override"))
    check(ov is not None, "the daemon's pilot override STATUSTEXT")
    out["override"] = ov.text
    check(ov.text == "pilot override: mode changed to %d" % LOITER, "names the mode: %r" % ov.text)
    check(ov.severity == mavlink.MAV_SEVERITY_WARNING, "severity WARNING, got %d" % ov.severity)
    check(st.wait(["NAMED_VALUE_FLOAT"], 10, is_phase(PHASE_PILOT_OVERRIDE)) is not None,
          "lw_phase 5")

    # Watch the vehicle for --watch s of its own time: LOITER throughout, no decisions.
    decisions_before = len(st.decisions)
    first = None
    modes = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        m = st.wait(["LOCAL_POSITION_NED", "HEARTBEAT"], 2)
        if m is None:
            continue
        if m.get_type() == "HEARTBEAT":
            if m.type == mavlink.MAV_TYPE_AIRSHIP:
                modes.append(m.custom_mode)
            continue
        t = m.time_boot_ms / 1000.0
        first = t if first is None else first
        if t - first >= args.watch:
            break
    check(first is not None and t - first >= args.watch,
          "%.0f s of vehicle time watched" % args.watch)
    out["heartbeats_watched"] = len(modes)
    check(len(modes) >= 0.8 * args.watch, "a heartbeat a second, got %d" % len(modes))
    check(all(m == LOITER for m in modes), "LOITER throughout, got %r" % sorted(set(modes)))
    check(len(st.decisions) == decisions_before, "no decision after the override")

    # Resume: the daemon guides once again and flies.
    r = command(st, COMPANION, mavlink.MAV_CMD_DO_PAUSE_CONTINUE, [1, 0, 0, 0, 0, 0, 0])
    check(r == mavlink.MAV_RESULT_ACCEPTED, "resume accepted, got %r" % r)
    att = st.wait(["ATTITUDE"], 5)
    lp = st.wait(["LOCAL_POSITION_NED"], 5)
    check(st.wait(["STATUSTEXT"], args.timeout, lambda m: m.text == "flying") is not None,
          "flying after the resume; texts: %r; yaw %r; pos %r" % (st.texts, att and math.degrees(att.yaw), lp and (lp.x, lp.y, lp.vx, lp.vy)))
    hb = st.wait(["HEARTBEAT"], 20,
                 lambda m: m.type == mavlink.MAV_TYPE_AIRSHIP and m.custom_mode == VELOCITY)
    check(hb is not None, "VELOCITY again after the resume")
    out["texts"] = st.texts
    return out


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("takeover")
    t.add_argument("--port", type=int, required=True)
    t.add_argument("--watch", type=float, default=60.0)
    t.add_argument("--timeout", type=float, default=60.0)
    report(takeover, ap.parse_args())


if __name__ == "__main__":
    main()
