#!/usr/bin/env python3
"""The daemon as a MAVLink router: what it passes between the ground link and the flight
controller, and in which MAVLink version it answers (MAVLink's routing rules,
https://mavlink.io/en/guide/routing.html). The test around it (tests/daemon/citizen.rs) sits
a relay between the daemon and the SITL that records what reaches the vehicle and injects, as
the vehicle, a frame of a message id no dialect lists (`--from-vehicle HEX`) and two
COMMAND_ACKs: one to this station (255/190, command 183), one to a system never seen (42).

Run with MAVLINK20=1 (the MAVLink 1 station uses pymavlink's MAVLink 1 codec whatever it
says). Every wait is bounded. Prints one JSON object on stdout; exit status 0 when every
check passed, 1 with the failed check named otherwise.

  gcs_routing.py --port PORT --from-vehicle HEX [--timeout S]

- `unknown`: a MAVLink 2 station (255/190) sends a frame of message id 703710 (the relay
  must see it byte for byte: `sent` in the output) and receives the vehicle's frame of that
  id byte for byte (pymavlink shows it as UNKNOWN_703710);
- `v1`: a MAVLink 1 station (254/190, pymavlink's v1.0 codec) gets the daemon's heartbeat,
  its 8 PARAM_VALUEs and the COMMAND_ACK of a command id no dialect lists (31337) in
  MAVLink 1, while the MAVLink 2 station still gets the daemon's heartbeat in MAVLink 2;
- `unseen`: the MAVLink 2 station sends COMMAND_LONG to component 77 of the vehicle and
  PARAM_REQUEST_LIST to system 42, neither ever seen (the relay must see neither), and
  PARAM_REQUEST_READ to 1/1 (seen: the relay must see it); of the vehicle's two injected
  acks the station gets its own and not system 42's.
"""
import argparse
import json
import os
import struct
import sys

if os.environ.get("MAVLINK20") != "1":
    print(json.dumps({"ok": False, "failed": "MAVLINK20=1 is not set"}))
    sys.exit(1)

from pymavlink import mavutil  # noqa: E402

from conftest import COMPANION, Station, V1Link  # noqa: E402
from gcs_daemon import check, run_steps  # noqa: E402

mavlink = mavutil.mavlink
QGC = (255, 190)
V1_STATION = (254, 190)
UNKNOWN_ID = 703710
STX_V1, STX_V2 = 0xFE, 0xFD


def unknown_frame(seq, source, payload):
    """A MAVLink 2 frame of UNKNOWN_ID: no dialect lists it, so nobody can check its
    checksum (0xBEEF here)."""
    head = struct.pack("<BBBBBBB", STX_V2, len(payload), 0, 0, seq, source[0], source[1])
    return head + struct.pack("<I", UNKNOWN_ID)[:3] + bytes(payload) + b"\xef\xbe"


def version_of(m):
    return {STX_V1: 1, STX_V2: 2}.get(bytes(m.get_msgbuf())[:1][0] if m.get_msgbuf() else 0)


def unknown(st, args):
    check(st.hello(args.timeout), "heartbeats of the vehicle and the daemon")
    sent = unknown_frame(9, QGC, [0x10, 0x20, 0x30, 0x40])
    st.conn.write(sent)
    want = bytes.fromhex(args.from_vehicle)
    got = st.wait(lambda m: m.get_type() == "UNKNOWN_%d" % UNKNOWN_ID
                  and bytes(m.get_msgbuf()) == want, args.timeout)
    check(got is not None, "the vehicle's frame of an unknown id reached the station as it was")
    return {"sent": sent.hex()}


def v1(st2, args):
    t = args.timeout
    st = Station(V1Link(args.port, V1_STATION))
    check(st.hello(t, components=[COMPANION]), "the daemon's heartbeat at the MAVLink 1 station")
    st.conn.mav.param_request_list_send(1, COMPANION)
    names = {}
    st.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.get_srcComponent() == COMPANION
            and names.setdefault(m.param_id, version_of(m)) is None or len(names) == 8, t)
    check(len(names) == 8, "8 PARAM_VALUEs at the MAVLink 1 station: %s" % sorted(names))
    st.conn.mav.command_long_send(1, COMPANION, 31337, 0, 0, 0, 0, 0, 0, 0, 0)
    a = st.ack_of(31337, t)
    check(a is not None and a.result == mavlink.MAV_RESULT_UNSUPPORTED,
          "COMMAND_LONG 31337 answered UNSUPPORTED at the MAVLink 1 station: %s" % a)
    ours = [m for m in st.seen if m.get_srcComponent() == COMPANION]
    versions = sorted({version_of(m) for m in ours})
    check(versions == [1], "the daemon's messages to the MAVLink 1 station in MAVLink 1: %s"
          % sorted({(m.get_type(), version_of(m)) for m in ours}))
    # Meanwhile the MAVLink 2 station is still answered in MAVLink 2.
    hb = st2.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == COMPANION, t)
    check(hb is not None and version_of(hb) == 2,
          "the daemon's heartbeat at the MAVLink 2 station in MAVLink 2")
    return {"v1_from_daemon": len(ours), "v1_types": sorted({m.get_type() for m in ours})}


def unseen(st, args):
    st.conn.mav.command_long_send(1, 77, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                  1, 0, 0, 0, 0, 0, 0)
    st.conn.mav.param_request_list_send(42, 1)
    st.conn.mav.param_request_read_send(1, 1, b"SYSID_THISMAV", -1)
    mine = st.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == 183, args.timeout)
    check(mine is not None and (mine.target_system, mine.target_component) == QGC,
          "the vehicle's ack to the station reached it: %s" % mine)
    st.wait(lambda m: False, 2.0)
    to_42 = [m for m in st.seen if m.get_type() == "COMMAND_ACK" and m.target_system == 42]
    check(not to_42, "the vehicle's ack to system 42 (never seen) did not: %s" % to_42)
    return {}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--from-vehicle", required=True)
    ap.add_argument("--timeout", type=float, default=10.0)
    args = ap.parse_args()
    st = Station(mavutil.mavlink_connection(
        "udpout:127.0.0.1:%d" % args.port, source_system=QGC[0], source_component=QGC[1]))
    run_steps([(name, lambda f=f: f(st, args)) for name, f in
               [("unknown", unknown), ("v1", v1), ("unseen", unseen)]])


if __name__ == "__main__":
    main()
