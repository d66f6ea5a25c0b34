#!/usr/bin/env python3
"""A pymavlink ground station uploading a new destination to the leeway daemon (`leeway fly`)
with the MAVLink mission protocol, on a SIGNED link.

Run with MAVLINK20=1. Every wait is bounded. Prints one JSON object on stdout; exit status 0
when every check passed, 1 with the failed check named otherwise.

  gcs_mission.py --port PORT --key-file F --x X --y Y [--timeout S]

Checks, in order: the daemon's heartbeat; an UNSIGNED MISSION_COUNT (from a second
connection) gets no answer; the signed upload MISSION_COUNT(1) -> MISSION_REQUEST_INT(0) ->
MISSION_ITEM_INT NAV_WAYPOINT (MAV_FRAME_LOCAL_NED, x, y in m * 1e4) -> MISSION_ACK
MAV_MISSION_ACCEPTED; the "replanned:" STATUSTEXT and the lw_rp_ms value; the download
(MISSION_REQUEST_LIST -> MISSION_COUNT 1 -> MISSION_REQUEST_INT 0 -> MISSION_ITEM_INT) gives
the new destination back.
"""
import argparse
import json
import os
import sys
import time

if os.environ.get("MAVLINK20") != "1":
    print(json.dumps({"ok": False, "failed": "MAVLINK20=1 is not set"}))
    sys.exit(1)

# The station's plumbing (signed connection, heartbeat, checks) is gcs_daemon.py's.
from gcs_daemon import COMPANION, CheckFailed, check, connect, heartbeat, mavlink  # noqa: E402


def wait(conn, pred, secs, texts):
    """Receive until pred(msg) holds, at most `secs`; a heartbeat every second."""
    deadline = time.time() + secs
    last_hb = 0.0
    while time.time() < deadline:
        if time.time() - last_hb > 1.0:
            heartbeat(conn)
            last_hb = time.time()
        m = conn.recv_match(blocking=True, timeout=0.2)
        if m is None:
            continue
        if m.get_type() == "STATUSTEXT":
            texts.append(m.text)
        if pred(m):
            return m
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--key-file", required=True)
    ap.add_argument("--x", type=float, required=True)
    ap.add_argument("--y", type=float, required=True)
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()
    key = bytes.fromhex(open(a.key_file).read().strip())
    out = {"ok": False}
    texts = []
    conn = connect(a.port, key)
    try:
        hb = wait(conn, lambda m: m.get_type() == "HEARTBEAT"
                  and m.get_srcComponent() == COMPANION, a.timeout, texts)
        check(hb is not None, "the daemon's heartbeat")
        # An unsigned upload: refused by the link, so no MISSION_REQUEST_INT answers it.
        rogue = connect(a.port)
        heartbeat(rogue)
        rogue.mav.mission_count_send(1, COMPANION, 1, mavlink.MAV_MISSION_TYPE_MISSION)
        got = wait(rogue, lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK"), 3.0, [])
        check(got is None, "an unsigned MISSION_COUNT got no answer")
        out["unsigned_answered"] = False
        # The signed upload; the count is sent again (as ground stations do) until asked.
        req = None
        for _ in range(5):
            conn.mav.mission_count_send(1, COMPANION, 1, mavlink.MAV_MISSION_TYPE_MISSION)
            req = wait(conn, lambda m: m.get_type() == "MISSION_REQUEST_INT", 2.0, texts)
            if req is not None:
                break
        check(req is not None and req.seq == 0, "MISSION_REQUEST_INT 0")
        conn.mav.mission_item_int_send(
            1, COMPANION, 0, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_CMD_NAV_WAYPOINT,
            0, 1, 0, 0, 0, 0, int(round(a.x * 1e4)), int(round(a.y * 1e4)), 5.0,
            mavlink.MAV_MISSION_TYPE_MISSION)
        ack = wait(conn, lambda m: m.get_type() == "MISSION_ACK", 10.0, texts)
        check(ack is not None, "MISSION_ACK")
        out["ack"] = ack.type
        check(ack.type == mavlink.MAV_MISSION_ACCEPTED, "MISSION_ACK accepted (got %d)" % ack.type)
        rp = wait(conn, lambda m: m.get_type() == "STATUSTEXT" and m.text.startswith("replanned:"),
                  a.timeout, texts)
        check(rp is not None, "the replanned STATUSTEXT")
        out["replanned"] = rp.text
        ms = wait(conn, lambda m: m.get_type() == "NAMED_VALUE_FLOAT" and m.name == "lw_rp_ms",
                  5.0, texts)
        check(ms is not None and ms.value > 0, "lw_rp_ms")
        out["replan_ms"] = ms.value
        # Download: the new destination.
        conn.mav.mission_request_list_send(1, COMPANION, mavlink.MAV_MISSION_TYPE_MISSION)
        c = wait(conn, lambda m: m.get_type() == "MISSION_COUNT", 5.0, texts)
        check(c is not None and c.count == 1, "MISSION_COUNT 1")
        conn.mav.mission_request_int_send(1, COMPANION, 0, mavlink.MAV_MISSION_TYPE_MISSION)
        it = wait(conn, lambda m: m.get_type() == "MISSION_ITEM_INT", 5.0, texts)
        check(it is not None, "MISSION_ITEM_INT 0")
        conn.mav.mission_ack_send(1, COMPANION, mavlink.MAV_MISSION_ACCEPTED,
                                  mavlink.MAV_MISSION_TYPE_MISSION)
        out["downloaded"] = [it.x / 1e4, it.y / 1e4]
        check(it.frame == mavlink.MAV_FRAME_LOCAL_NED, "the downloaded frame")
        check(abs(it.x / 1e4 - a.x) < 1e-3 and abs(it.y / 1e4 - a.y) < 1e-3,
              "the downloaded destination")
        out["ok"] = True
    except CheckFailed as e:
        out["failed"] = str(e)
    out["texts"] = texts
    print(json.dumps(out))
    sys.exit(0 if out["ok"] else 1)


if __name__ == "__main__":
    main()
