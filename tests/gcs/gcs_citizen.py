#!/usr/bin/env python3
"""The daemon as a MAVLink citizen: each request a ground station may send component 191
(or the vehicle), sent as the tool sends it, and the answer MAVLink's protocols expect.

Run with MAVLINK20=1. Every wait is bounded (a few seconds each). Prints one JSON object on
stdout; exit status 0 when every check passed, 1 with the failed check named otherwise.

  gcs_citizen.py --port PORT [--timeout S]

Each exchange is its own station (its own UDP port, source 255/190 as QGroundControl or
255/230 as MAVProxy), so the daemon sees each as a new ground station:
- `push`: QGroundControl's parameter load from the autopilot (PARAM_REQUEST_LIST to 1/1,
  what it sends when MAVFTP is off or failed; with MAVFTP it is FILE_TRANSFER_PROTOCOL to
  1/1): the daemon's 8 PARAM_VALUEs from 1/191 come too, unasked;
- `ftp`: MAVProxy's `param fetch` with `set target_component 191`: MAVFTP OpenFileRO of
  `@PARAM/param.pck?withdefaults=1` packed as MAVProxy/modules/mavproxy_ftp.py packs it:
  a NAK (FileNotFound) from 191, sequence + 1, addressed to the station;
- `commands`: COMMAND_LONG of ids the dialect does not list (31337) and COMMAND_INT (65000)
  to 191: COMMAND_ACK UNSUPPORTED naming the id; DO_PAUSE_CONTINUE p1 = 2 (COMMAND_INT):
  DENIED;
- `mission`: MISSION_CLEAR_ALL (DENIED, and the reason in chunked STATUSTEXTs that share
  a non-zero id and read back as one line), MISSION_WRITE_PARTIAL_LIST (UNSUPPORTED),
  MISSION_SET_CURRENT 0 (MISSION_CURRENT from 191), MISSION_REQUEST_LIST of type ALL
  (MISSION_ACK INVALID), the legacy MISSION_REQUEST (MISSION_ITEM, not MISSION_ITEM_INT);
- `time`: PING to everyone (an answer from 191 addressed to the station) and TIMESYNC
  (pymavlink's has no target: to everyone; ts1 echoed, tc1 the daemon's clock);
- `start`: COMMAND_INT MAV_CMD_MISSION_START to 191 (ACCEPTED, as by COMMAND_LONG); the
  flight controller's acks of the daemon's own arm and mode requests (to 1/191) do not reach
  the station.
"""
import argparse
import json
import os
import struct
import sys
import time

if os.environ.get("MAVLINK20") != "1":
    print(json.dumps({"ok": False, "failed": "MAVLINK20=1 is not set"}))
    sys.exit(1)

from pymavlink import mavutil  # noqa: E402

from conftest import Station  # noqa: E402  (the receive loop the scripts share)
from gcs_daemon import COMPANION, check, run_steps  # noqa: E402

mavlink = mavutil.mavlink
VEHICLE = 1
QGC = (255, 190)
MAVPROXY = (255, 230)


def station(port, source):
    """A ground station of its own (its own UDP port) with the shared receive loop."""
    return Station(mavutil.mavlink_connection(
        "udpout:127.0.0.1:%d" % port, source_system=source[0], source_component=source[1]))


def hello(st, t):
    check(st.hello(t), "heartbeats of the vehicle and the daemon")


def push(port, t):
    st = station(port, QGC)
    hello(st, t)
    st.conn.mav.param_request_list_send(1, VEHICLE)
    names = set()
    st.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.get_srcComponent() == COMPANION
            and names.add(m.param_id) or len(names) == 8, t)
    check(len(names) == 8 and "LW_SP_HZ" in names,
          "the daemon's parameters pushed with the autopilot's list: %s" % sorted(names))
    return {"pushed": sorted(names)}


def ftp(port, t):
    st = station(port, MAVPROXY)
    hello(st, t)
    path = b"@PARAM/param.pck?withdefaults=1"
    seq = 41
    # MAVProxy's FTP_OP.pack: "<HBBBBBBI" seq, session, opcode, size, req_opcode,
    # burst_complete, pad, offset; then the path, padded to 251 bytes.
    hdr = struct.pack("<HBBBBBBI", seq, 0, 4, len(path), 0, 0, 0, 0)
    payload = list(hdr + path) + [0] * (251 - len(hdr) - len(path))
    sent = time.monotonic()
    st.conn.mav.file_transfer_protocol_send(0, 1, COMPANION, payload)
    r = st.wait(st.ours("FILE_TRANSFER_PROTOCOL"), t)
    check(r is not None, "a MAVFTP answer from 191")
    took = time.monotonic() - sent
    b = bytes(r.payload)
    rseq, _session, opcode, size, req_opcode = struct.unpack("<HBBBB", b[:6])
    check((r.target_system, r.target_component) == MAVPROXY, "the NAK addressed to the station")
    check((rseq, opcode, size, req_opcode, b[12]) == (seq + 1, 129, 1, 4, 10),
          "NAK FileNotFound of OpenFileRO, seq + 1: %s" % ((rseq, opcode, size, req_opcode, b[12]),))
    return {"ftp_nak_s": round(took, 3)}


def commands(port, t):
    st = station(port, QGC)
    hello(st, t)
    st.conn.mav.command_long_send(1, COMPANION, 31337, 0, 0, 0, 0, 0, 0, 0, 0)
    a = st.ack_of(31337, t)
    check(a is not None and a.result == mavlink.MAV_RESULT_UNSUPPORTED,
          "COMMAND_LONG 31337 answered UNSUPPORTED: %s" % a)
    st.conn.mav.command_int_send(1, COMPANION, 0, 65000, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    a = st.ack_of(65000, t)
    check(a is not None and a.result == mavlink.MAV_RESULT_UNSUPPORTED,
          "COMMAND_INT 65000 answered UNSUPPORTED: %s" % a)
    check(a.target_system == QGC[0] and a.target_component == QGC[1], "the ack names the station")
    st.conn.mav.command_int_send(1, COMPANION, 0, mavlink.MAV_CMD_DO_PAUSE_CONTINUE, 0, 0,
                                 2, 0, 0, 0, 0, 0, 0)
    a = st.ack_of(mavlink.MAV_CMD_DO_PAUSE_CONTINUE, t)
    check(a is not None and a.result == mavlink.MAV_RESULT_DENIED,
          "DO_PAUSE_CONTINUE p1 = 2 DENIED: %s" % a)
    return {}


def mission(port, t):
    st = station(port, MAVPROXY)
    hello(st, t)
    m_ack = lambda m: m.get_type() == "MISSION_ACK" and m.get_srcComponent() == COMPANION  # noqa: E731
    # MAVProxy's `wp clear` with target_component 191.
    st.conn.mav.mission_clear_all_send(1, COMPANION, mavlink.MAV_MISSION_TYPE_MISSION)
    a = st.wait(m_ack, t)
    check(a is not None and a.type == mavlink.MAV_MISSION_DENIED, "MISSION_CLEAR_ALL DENIED: %s" % a)
    groups = {}

    def last_clear_chunk(m):
        if m.get_type() != "STATUSTEXT" or m.get_srcComponent() != COMPANION or m.id == 0:
            return False
        groups.setdefault(m.id, []).append(m)
        return len(m.text) < 50 and "mission clear" in "".join(c.text for c in groups[m.id])

    last = st.wait(last_clear_chunk, t)
    check(last is not None, "the reason in chunked STATUSTEXTs with a non-zero id: %s"
          % [(m.id, m.text) for m in st.seen if m.get_type() == "STATUSTEXT"])
    chunks = sorted(groups[last.id], key=lambda c: c.chunk_seq)
    text = "".join(c.text for c in chunks)
    check(len(chunks) >= 2 and [c.chunk_seq for c in chunks] == list(range(len(chunks))),
          "numbered chunks: %s" % [(c.chunk_seq, c.text) for c in chunks])
    check("upload a new one, or hold" in text, "the chunks read back as one line: %r" % text)
    st.conn.mav.mission_write_partial_list_send(1, COMPANION, 0, 0,
                                                mavlink.MAV_MISSION_TYPE_MISSION)
    a = st.wait(m_ack, t)
    check(a is not None and a.type == mavlink.MAV_MISSION_UNSUPPORTED,
          "MISSION_WRITE_PARTIAL_LIST UNSUPPORTED: %s" % a)
    st.conn.mav.mission_set_current_send(1, COMPANION, 0)
    c = st.wait(st.ours("MISSION_CURRENT"), t)
    check(c is not None and c.seq == 0, "MISSION_SET_CURRENT 0 answered MISSION_CURRENT 0: %s" % c)
    st.conn.mav.mission_request_list_send(1, COMPANION, mavlink.MAV_MISSION_TYPE_ALL)
    a = st.wait(m_ack, t)
    check(a is not None and a.type == mavlink.MAV_MISSION_INVALID
          and a.mission_type == mavlink.MAV_MISSION_TYPE_ALL,
          "MISSION_REQUEST_LIST of type ALL refused INVALID: %s" % a)
    st.conn.mav.mission_request_send(1, COMPANION, 0, mavlink.MAV_MISSION_TYPE_MISSION)
    item = st.wait(lambda m: m.get_type() in ("MISSION_ITEM", "MISSION_ITEM_INT")
                   and m.get_srcComponent() == COMPANION, t)
    check(item is not None and item.get_type() == "MISSION_ITEM",
          "the legacy MISSION_REQUEST answered with MISSION_ITEM: %s" % item)
    return {"clear_chunks": len(chunks)}


def time_sync(port, t):
    st = station(port, QGC)
    hello(st, t)
    st.conn.mav.ping_send(123456, 7, 0, 0)
    p = st.wait(lambda m: m.get_type() == "PING" and m.get_srcComponent() == COMPANION, t)
    check(p is not None and (p.seq, p.time_usec, p.target_system, p.target_component)
          == (7, 123456, QGC[0], QGC[1]), "PING answered from 191 to the station: %s" % p)
    # pymavlink 2.4.50's TIMESYNC has no target fields: a request to everyone.
    st.conn.mav.timesync_send(0, 987654321)
    s = st.wait(lambda m: m.get_type() == "TIMESYNC" and m.get_srcComponent() == COMPANION, t)
    check(s is not None and s.ts1 == 987654321 and s.tc1 > 0, "TIMESYNC answered: %s" % s)
    return {}


def start(port, t):
    st = station(port, QGC)
    hello(st, t)
    st.conn.mav.command_int_send(1, COMPANION, 0, mavlink.MAV_CMD_MISSION_START, 0, 0,
                                 0, 0, 0, 0, 0, 0, 0)
    a = st.ack_of(mavlink.MAV_CMD_MISSION_START, t)
    check(a is not None and a.result == mavlink.MAV_RESULT_ACCEPTED,
          "COMMAND_INT MISSION_START ACCEPTED: %s" % a)
    # The daemon arms and asks for guided: the vehicle's acks to it are its own.
    st.wait(lambda m: False, 5.0)
    leaked = [m for m in st.seen if m.get_type() == "COMMAND_ACK"
              and m.get_srcComponent() == VEHICLE and m.target_component == COMPANION]
    check(not leaked, "the vehicle's acks to the daemon stay off the ground link: %s" % leaked)
    acks = [m for m in st.seen if m.get_type() == "COMMAND_ACK"]
    return {"acks_seen": len(acks)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--timeout", type=float, default=10.0)
    args = ap.parse_args()
    run_steps([(name, lambda f=f: f(args.port, args.timeout)) for name, f in
               [("push", push), ("ftp", ftp), ("commands", commands), ("mission", mission),
                ("time", time_sync), ("start", start)]])


if __name__ == "__main__":
    main()
