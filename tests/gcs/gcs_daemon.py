#!/usr/bin/env python3
"""A pymavlink ground station for the leeway companion daemon (`leeway fly`), on a SIGNED link.

Run with MAVLINK20=1 (pymavlink otherwise speaks MAVLink 1 until it hears a v2 frame, and
signing needs MAVLink 2). Every wait is bounded. Prints one JSON object on stdout; exit status
0 when every check passed, 1 with the failed check named otherwise.

  gcs_daemon.py fly --port PORT --key-file F [--timeout S]

Checks, in order: both heartbeats (the vehicle's and the daemon's, component 191,
MAV_TYPE_ONBOARD_CONTROLLER); the parameter list; PARAM_SET of LW_TLM_TMO read back; an
UNSIGNED MISSION_START (from a second connection) gets no answer and starts nothing; a signed
MISSION_START is accepted; NAMED_VALUE_FLOAT decisions arrive; the "goal reached" STATUSTEXT.
"""
import argparse
import json
import os
import sys
import time

if os.environ.get("MAVLINK20") != "1":
    print(json.dumps({"ok": False, "failed": "MAVLINK20=1 is not set"}))
    sys.exit(1)

from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink
COMPANION = 191


class CheckFailed(Exception):
    pass


def check(cond, what):
    if not cond:
        raise CheckFailed(what)


def run_steps(steps):
    """Run the named steps in order (each a function of no arguments returning a dict for
    the output), print the one JSON line a script reports and exit: 0 when every check
    passed, 1 with the failed step and check named."""
    out = {"ok": False}
    step = None
    try:
        for step, f in steps:
            out.update(f())
        out["ok"] = True
    except CheckFailed as e:
        out["failed"] = "%s: %s" % (step, e)
    print(json.dumps(out))
    sys.exit(0 if out["ok"] else 1)


def connect(port, key=None):
    conn = mavutil.mavlink_connection(
        "udpout:127.0.0.1:%d" % port, source_system=255, source_component=190
    )
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True)
    return conn


def heartbeat(conn):
    conn.mav.heartbeat_send(
        mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
    )


class Station:
    def __init__(self, conn):
        self.conn = conn
        self.last_hb = 0.0
        self.texts = []
        self.decisions = []

    def wait(self, types, timeout, cond=lambda m: True):
        """The first message of `types` satisfying `cond` within `timeout` wall seconds;
        remembers every STATUSTEXT and decision seen on the way."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if time.monotonic() - self.last_hb > 0.5:
                heartbeat(self.conn)
                self.last_hb = time.monotonic()
            m = self.conn.recv_match(blocking=True, timeout=0.2)
            if m is None:
                continue
            t = m.get_type()
            if t == "STATUSTEXT":
                self.texts.append(m.text)
            elif t == "NAMED_VALUE_FLOAT" and m.name == "lw_action":
                self.decisions.append((m.time_boot_ms, m.value))
            if t in types and cond(m):
                return m
        return None


def fly(args):
    key = bytes.fromhex(open(args.key_file).read().strip())
    st = Station(connect(args.port, key))
    out = {}
    comp = st.wait(
        ["HEARTBEAT"],
        20,
        lambda m: m.get_srcComponent() == COMPANION
        and m.type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
    )
    check(comp is not None, "daemon heartbeat (component 191, ONBOARD_CONTROLLER)")
    veh = st.wait(["HEARTBEAT"], 20, lambda m: m.type == mavlink.MAV_TYPE_AIRSHIP)
    check(veh is not None, "vehicle heartbeat through the daemon")
    out["vehicle_component"] = veh.get_srcComponent()

    # Parameters: the list, then a set read back.
    st.conn.mav.param_request_list_send(1, COMPANION)
    names = {}
    deadline = time.monotonic() + 10
    while len(names) < 8 and time.monotonic() < deadline:
        p = st.wait(["PARAM_VALUE"], 2, lambda m: m.get_srcComponent() == COMPANION)
        if p is not None:
            names[p.param_id] = p.param_value
    check(len(names) == 8, "8 parameters listed, got %r" % names)
    out["params"] = names
    st.conn.mav.param_set_send(
        1, COMPANION, b"LW_TLM_TMO", 3.0, mavlink.MAV_PARAM_TYPE_REAL32
    )
    p = st.wait(["PARAM_VALUE"], 5, lambda m: m.param_id == "LW_TLM_TMO")
    check(p is not None and abs(p.param_value - 3.0) < 1e-6, "LW_TLM_TMO set to 3")
    out["set_param"] = p.param_value

    # An unsigned start, from a second connection, is refused: no ack, no flight.
    rogue = connect(args.port)
    heartbeat(rogue)
    rogue.mav.command_long_send(1, COMPANION, mavlink.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = None
    deadline = time.monotonic() + 2
    while time.monotonic() < deadline and ack is None:
        ack = rogue.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
    check(ack is None, "no answer to an unsigned MISSION_START")
    flying = st.wait(["STATUSTEXT"], 2, lambda m: m.text == "flying")
    check(flying is None, "an unsigned MISSION_START started nothing")

    # A signed start is accepted.
    result = None
    for _ in range(10):
        st.conn.mav.command_long_send(
            1, COMPANION, mavlink.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0
        )
        a = st.wait(["COMMAND_ACK"], 2, lambda m: m.command == mavlink.MAV_CMD_MISSION_START)
        if a is not None and a.result == mavlink.MAV_RESULT_ACCEPTED:
            result = a.result
            break
    check(result == mavlink.MAV_RESULT_ACCEPTED, "signed MISSION_START accepted")

    goal = st.wait(
        ["STATUSTEXT"],
        args.timeout,
        lambda m: m.text == "goal reached" or m.text.startswith("hold:") or "CRASH" in m.text,
    )
    out["texts"] = st.texts
    out["decisions"] = len(st.decisions)
    check(goal is not None, "the flight ended in time")
    check(goal.text == "goal reached", "goal reached, got %r" % goal.text)
    check(len(st.decisions) >= 5, "decisions as NAMED_VALUE_FLOAT")
    return out


def report(run, args):
    """Run the checks `run(args)`; print their JSON on stdout, ok or the failed check named
    (then exit 1)."""
    try:
        out = run(args)
        out["ok"] = True
        print(json.dumps(out))
    except CheckFailed as e:
        print(json.dumps({"ok": False, "failed": str(e)}))
        sys.exit(1)


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fly")
    f.add_argument("--port", type=int, required=True)
    f.add_argument("--key-file", required=True)
    f.add_argument("--timeout", type=float, default=120.0)
    report(fly, ap.parse_args())


if __name__ == "__main__":
    main()
