#!/usr/bin/env python3
"""A pymavlink ground station that checks the leeway SITL vehicle (and leeway's .tlog files).

Run with MAVLINK20=1 (the tests set it). Every wait is bounded. Prints one JSON object on
stdout; exit status 0 when every check passed, 1 with the failed check named otherwise.

  gcs_check.py vehicle --port PORT [--key-file F] [--turn-rate R]
  gcs_check.py unsigned-ignored --port PORT
  gcs_check.py tlog --path FILE
"""
import argparse
import json
import math
import os
import socket
import sys
import time

if os.environ.get("MAVLINK20") != "1":
    print(json.dumps({"ok": False, "failed": "MAVLINK20=1 is not set"}))
    sys.exit(1)

from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink


class CheckFailed(Exception):
    pass


def check(cond, what):
    if not cond:
        raise CheckFailed(what)


def connect(port, key_file=None):
    conn = mavutil.mavlink_connection(
        "udpout:127.0.0.1:%d" % port, source_system=255, source_component=190
    )
    if key_file:
        key = bytes.fromhex(open(key_file).read().strip())
        conn.setup_signing(key, sign_outgoing=True)
    return conn


def heartbeat(conn):
    conn.mav.heartbeat_send(
        mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
    )


def wait(conn, types, timeout, cond=lambda m: True, keepalive=True):
    """The first message of `types` satisfying `cond` within `timeout` wall seconds."""
    deadline = time.monotonic() + timeout
    last_hb = 0.0
    while time.monotonic() < deadline:
        if keepalive and time.monotonic() - last_hb > 0.5:
            heartbeat(conn)
            last_hb = time.monotonic()
        m = conn.recv_match(type=types, blocking=True, timeout=0.2)
        if m is not None and cond(m):
            return m
    return None


def command(conn, cmd, p1=0, p2=0, p3=0, p4=0, p5=0, p6=0, p7=0, timeout=10):
    conn.mav.command_long_send(1, 1, cmd, 0, p1, p2, p3, p4, p5, p6, p7)
    ack = wait(conn, "COMMAND_ACK", timeout, lambda m: m.command == cmd)
    check(ack is not None, "COMMAND_ACK for command %d" % cmd)
    return ack.result


def setpoint(conn, surge, yaw_rate, z, frame=mavlink.MAV_FRAME_BODY_NED, mask=1523):
    conn.mav.set_position_target_local_ned_send(
        0, 1, 1, frame, mask, 0, 0, z, surge, 0, 0, 0, 0, 0, 0, yaw_rate
    )


def vehicle(args):
    out = {}
    conn = connect(args.port, args.key_file)
    heartbeat(conn)
    hb = wait(conn, "HEARTBEAT", 15, lambda m: m.get_srcSystem() == 1)
    check(hb is not None, "a HEARTBEAT from system 1")
    check(hb.type == mavlink.MAV_TYPE_AIRSHIP, "HEARTBEAT type is MAV_TYPE_AIRSHIP")
    check(hb.get_srcComponent() == 1, "HEARTBEAT from component 1")
    out["mode_name"] = mavutil.mode_string_v10(hb)
    out["signed"] = bool(getattr(hb, "_signed", False))
    if args.key_file:
        check(conn.mav.signing.sig_count > 0, "signed frames were verified")

    # Garbage from another socket (another peer) must not hurt.
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    junk.sendto(b"\xfd\x20\x00\x00garbage-garbage-garbage", ("127.0.0.1", args.port))
    junk.sendto(b"\xfe\x09" + bytes(20), ("127.0.0.1", args.port))
    junk.close()

    check(command(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_ACCEPTED,
          "arming accepted")
    check(command(conn, mavlink.MAV_CMD_DO_SET_MODE,
                  mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2) == mavlink.MAV_RESULT_ACCEPTED,
          "guided (custom mode 2) accepted")
    check(command(conn, mavlink.MAV_CMD_DO_SET_MODE,
                  mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 9) == mavlink.MAV_RESULT_DENIED,
          "custom mode 9 denied")
    check(command(conn, mavlink.MAV_CMD_NAV_TAKEOFF) == mavlink.MAV_RESULT_UNSUPPORTED,
          "takeoff unsupported")
    check(command(conn, 65000) == mavlink.MAV_RESULT_UNSUPPORTED,
          "a command id no dialect lists is answered UNSUPPORTED")
    check(command(conn, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_WIND,
                  500000) == mavlink.MAV_RESULT_ACCEPTED, "SET_MESSAGE_INTERVAL accepted")
    check(command(conn, mavlink.MAV_CMD_REQUEST_MESSAGE,
                  mavlink.MAVLINK_MSG_ID_SYSTEM_TIME) == mavlink.MAV_RESULT_ACCEPTED,
          "REQUEST_MESSAGE accepted")

    hb = wait(conn, "HEARTBEAT", 10,
              lambda m: m.get_srcSystem() == 1 and m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    check(hb is not None, "an armed HEARTBEAT")
    check(hb.custom_mode == 2, "HEARTBEAT custom_mode 2 after the mode change")
    out["guided_mode_name"] = mavutil.mode_string_v10(hb)

    # A wrong frame is refused with a STATUSTEXT.
    setpoint(conn, 1.0, args.turn_rate, args.z, frame=mavlink.MAV_FRAME_LOCAL_NED)
    st = wait(conn, "STATUSTEXT", 10, lambda m: "frame" in m.text and "refused" in m.text)
    check(st is not None, "a STATUSTEXT refusing the LOCAL_NED setpoint")
    out["refusal"] = st.text

    # Fly the contract setpoint and measure the turn.
    samples = []
    deadline = time.monotonic() + 60
    last_sp = 0.0
    winds = []
    while time.monotonic() < deadline:
        if time.monotonic() - last_sp > 0.05:
            setpoint(conn, 1.0, args.turn_rate, args.z)
            heartbeat(conn)
            last_sp = time.monotonic()
        m = conn.recv_match(type=["ATTITUDE", "WIND", "WIND_COV", "GLOBAL_POSITION_INT"],
                            blocking=True, timeout=0.2)
        if m is None:
            continue
        t = m.get_type()
        if t == "ATTITUDE":
            samples.append((m.time_boot_ms / 1000.0, m.yaw, m.yawspeed))
            if samples[-1][0] - samples[0][0] > args.settle + args.window:
                break
        elif t in ("WIND", "WIND_COV") and len(winds) < 40:
            winds.append(m.to_dict())
        elif t == "GLOBAL_POSITION_INT":
            out["global_position"] = [m.lat, m.lon, m.relative_alt]
    check(len(samples) > 10, "ATTITUDE stream while flying")
    t0 = samples[0][0]
    late = [s for s in samples if s[0] - t0 > args.settle]
    check(len(late) >= 2, "ATTITUDE after the turn settled")
    dyaw = math.atan2(math.sin(late[-1][1] - late[0][1]), math.cos(late[-1][1] - late[0][1]))
    rate = dyaw / (late[-1][0] - late[0][0])
    out["turn_rate"] = rate
    out["yawspeed"] = late[-1][2]
    check(abs(rate - args.turn_rate) < args.tolerance, "turned at %.4f rad/s, wanted %.4f" % (rate, args.turn_rate))

    wind = [w for w in winds if w["mavpackettype"] == "WIND"]
    cov = [w for w in winds if w["mavpackettype"] == "WIND_COV"]
    check(wind and cov, "WIND and WIND_COV streamed")
    d = math.radians(wind[-1]["direction"])
    fx, fy = -wind[-1]["speed"] * math.cos(d), -wind[-1]["speed"] * math.sin(d)
    check(abs(fx - cov[-1]["wind_x"]) < 1e-3 and abs(fy - cov[-1]["wind_y"]) < 1e-3,
          "WIND (from) agrees with WIND_COV (towards)")
    out["wind_cov"] = [cov[-1]["wind_x"], cov[-1]["wind_y"]]
    out["wind_from_deg"] = wind[-1]["direction"]
    return out


def unsigned_ignored(args):
    """Against a vehicle that requires signing: an unsigned client hears nothing it can
    accept and gets no COMMAND_ACK."""
    conn = connect(args.port)
    conn.mav.command_long_send(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = wait(conn, "COMMAND_ACK", 3)
    check(ack is None, "no COMMAND_ACK to an unsigned command")
    return {"acked": False}


def tlog(args):
    log = mavutil.mavlink_connection(args.path)
    counts = {}
    first = last = None
    while True:
        m = log.recv_match()
        if m is None:
            break
        t = m.get_type()
        if t == "BAD_DATA":
            counts["BAD_DATA"] = counts.get("BAD_DATA", 0) + 1
            continue
        counts[t] = counts.get(t, 0) + 1
        ts = getattr(m, "_timestamp", None)
        first = ts if first is None else first
        last = ts
    check(counts.get("HEARTBEAT", 0) > 0, "HEARTBEAT in the tlog")
    check("BAD_DATA" not in counts, "no BAD_DATA in the tlog")
    return {"counts": counts, "first_timestamp": first, "last_timestamp": last}


def main():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="cmd", required=True)
    v = sub.add_parser("vehicle")
    v.add_argument("--port", type=int, required=True)
    v.add_argument("--key-file")
    v.add_argument("--turn-rate", type=float, default=0.1, help="commanded yaw rate, rad/s")
    v.add_argument("--z", type=float, default=-5.0, help="local NED z target, m")
    v.add_argument("--settle", type=float, default=5.0, help="vehicle seconds before measuring")
    v.add_argument("--window", type=float, default=10.0, help="vehicle seconds measured")
    v.add_argument("--tolerance", type=float, default=0.01, help="allowed rate error, rad/s")
    u = sub.add_parser("unsigned-ignored")
    u.add_argument("--port", type=int, required=True)
    t = sub.add_parser("tlog")
    t.add_argument("--path", required=True)
    args = p.parse_args()
    try:
        out = {"vehicle": vehicle, "unsigned-ignored": unsigned_ignored, "tlog": tlog}[args.cmd](args)
        out["ok"] = True
        print(json.dumps(out))
        return 0
    except CheckFailed as e:
        print(json.dumps({"ok": False, "failed": str(e)}))
        return 1


if __name__ == "__main__":
    sys.exit(main())
