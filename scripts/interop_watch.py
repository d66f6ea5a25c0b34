#!/usr/bin/env python3
"""The ground station of scripts/interop-ardupilot.sh: watches `leeway fly` (its ground link)
flying ArduPilot's Blimp SITL, and writes what it measured.

    MAVLINK20=1 python interop_watch.py GCS_PORT OUT_DIR WALL_LIMIT_S VEHICLE_LIMIT_S DEST_X DEST_Y \
        [TAKEOVER_AT_S RC_PORT] [--station STATION_AT_S STATION_TCP_PORT]

It sends a ground-station heartbeat (system 250, so it is never mistaken for the override
system 255) and records, from what the daemon forwards: LOCAL_POSITION_NED (the track),
ATTITUDE, the FC's HEARTBEAT (mode, armed), RC_CHANNELS (the sticks the FC flies), the
daemon's STATUSTEXTs, its `lw_phase` and decision values. It stops when the daemon's phase
leaves flying for good (hold, pilot override, refusal), or at either limit. Exit code 0 when
the goal was reached, 1 otherwise. Files: OUT_DIR/track.csv, OUT_DIR/summary.json.

With TAKEOVER_AT_S, the pilot's radio takes over at that vehicle time: from then on the
SITL's simulated receiver (UDP RC_PORT, eight little-endian uint16 pulses) gets centred
sticks and the mode switch (ch5) at 1700 µs, which selects MANUAL (FLTMODE5 = 1). The daemon
must end the flight (pilot override) and release its sticks: the watcher waits 5 s more of
vehicle time and measures when RC_CHANNELS ch1-4 show the radio's 1500 again after the FC
reported MANUAL. Exit code 0 when that took at most 1 s (a release frame; without one the
override would hold until RC_OVERRIDE_TIME, 3 s), 1 otherwise.

With --station, a second ground station takes over the sticks on a link the daemon does not
hear: from STATION_AT_S it connects to the SITL's second MAVLink port (SERIAL1, TCP
STATION_TCP_PORT) as system 255 (MAV_GCS_SYSID, the daemon's own override id) and sends
RC_CHANNELS_OVERRIDE pitch 1700 µs, yaw 1400 µs every 4 ms of wall time (25 Hz of vehicle
time at 10x, faster than the daemon's 10 Hz: the firmware's last writer wins). The daemon
must notice it in the FC's RC_CHANNELS (its stick watch) and end the flight as a pilot
override, sending no release (which would cancel the station's override) and no more
overrides: the watcher waits 5 s more of vehicle time and counts the RC_CHANNELS reports
after the daemon's verdict that still fly the station's pitch. Exit code 0 when the daemon
declared the takeover naming a stick channel, within 3 s of vehicle time of the station's
first frame, and at least 95 % of the reports after it fly the station's pulses.
"""
import socket
import struct
import json
import math
import os
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

PHASES = {0: "idle", 1: "engaging", 2: "flying", 3: "hold", 4: "failsafe", 5: "pilot override", 6: "refused"}


STATION_PITCH, STATION_YAW = 1700, 1400


def main():
    station_at = station_port = None
    identify = "--identify" in sys.argv
    if identify:
        sys.argv.remove("--identify")
    identified_at = None
    if "--station" in sys.argv:
        k = sys.argv.index("--station")
        station_at, station_port = float(sys.argv[k + 1]), int(sys.argv[k + 2])
        del sys.argv[k:k + 3]
    station = None
    station_first = station_sent = 0
    station_sent_at = 0.0
    declared_at = None
    after_declared = [0, 0]  # RC_CHANNELS reports after the verdict: [flying the station's, all]
    port, out = int(sys.argv[1]), sys.argv[2]
    wall_limit, vehicle_limit = float(sys.argv[3]), float(sys.argv[4])
    dest = (float(sys.argv[5]), float(sys.argv[6]))
    takeover_at = float(sys.argv[7]) if len(sys.argv) > 8 else None
    rc_port = int(sys.argv[8]) if len(sys.argv) > 8 else None
    rc_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if rc_port else None
    pilot_pulses = struct.pack("<8H", 1500, 1500, 1500, 1500, 1700, 1500, 1500, 1500)
    took_over_at = manual_at = released_at = None
    linger_until = None
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=250,
                                      source_component=190, dialect="ardupilotmega")
    w0 = time.time()
    boot_ms = 0
    first_seen = None  # (wall, vehicle ms) of the first timed message
    track, texts, decisions, rc_seen = [], [], [], {}
    mode = armed = None
    armed_at = goal_at = None
    phase = None
    phase_log = []
    att = None
    hb_at = 0.0
    ending = "wall limit"
    n = 0
    while n < 2_000_000:
        n += 1
        now = time.time()
        if now - hb_at >= 0.5:
            conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            hb_at = now
        if now - w0 > wall_limit:
            ending = "wall limit"
            break
        if boot_ms / 1000 > vehicle_limit:
            ending = "vehicle-time limit"
            break
        if linger_until is not None and boot_ms / 1000 >= linger_until:
            break
        if takeover_at is not None and boot_ms / 1000 >= takeover_at and armed:
            if took_over_at is None:
                took_over_at = boot_ms / 1000
                texts.append((took_over_at, "pilot radio: mode switch to 1700 (MANUAL)"))
            rc_sock.sendto(pilot_pulses, ("127.0.0.1", rc_port))
        if station_at is not None and boot_ms / 1000 >= station_at and armed:
            if station is None:
                station = mavutil.mavlink_connection(f"tcp:127.0.0.1:{station_port}", source_system=255,
                                                     source_component=190, dialect="ardupilotmega")
                station_first = boot_ms / 1000
                texts.append((station_first, f"second station (255/190, tcp {station_port}): pitch "
                                             f"{STATION_PITCH}, yaw {STATION_YAW}"))
            if now - station_sent_at >= 0.004:
                keep = 65535
                station.mav.rc_channels_override_send(1, 1, keep, STATION_PITCH, keep, STATION_YAW,
                                                      keep, keep, keep, keep)
                station_sent += 1
                station_sent_at = now
            while station.recv_match(blocking=False) is not None:
                pass
        msg = conn.recv_match(blocking=True, timeout=0.004 if station is not None else 0.2)
        if msg is None:
            continue
        t = msg.get_type()
        if t == "BAD_DATA":
            continue
        if hasattr(msg, "time_boot_ms") and t != "NAMED_VALUE_FLOAT" and msg.get_srcSystem() == 1:
            boot_ms = max(boot_ms, msg.time_boot_ms)
            if first_seen is None:
                first_seen = (time.time(), msg.time_boot_ms)
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if t == "HEARTBEAT" and src == (1, 1):
            a = bool(msg.base_mode & 128)
            if (msg.custom_mode, a) != (mode, armed):
                texts.append((boot_ms / 1000, f"FC mode {msg.custom_mode} armed {a}"))
            mode, armed = msg.custom_mode, a
            if a and armed_at is None:
                armed_at = boot_ms / 1000
            if took_over_at is not None and msg.custom_mode == 1 and manual_at is None:
                manual_at = boot_ms / 1000
        elif t == "ATTITUDE":
            att = msg
        elif t == "LOCAL_POSITION_NED":
            yaw = math.degrees(att.yaw) if att else float("nan")
            rate = math.degrees(att.yawspeed) if att else float("nan")
            if not track or msg.time_boot_ms - track[-1][0] * 1000 >= 200:
                track.append((msg.time_boot_ms / 1000, msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, yaw, rate))
        elif t == "RC_CHANNELS":
            key = (msg.chan1_raw, msg.chan2_raw, msg.chan3_raw, msg.chan4_raw)
            rc_seen[key] = rc_seen.get(key, 0) + 1
            if manual_at is not None and released_at is None and key == (1500, 1500, 1500, 1500) \
                    and msg.time_boot_ms / 1000 >= manual_at:
                released_at = msg.time_boot_ms / 1000
            if declared_at is not None:
                after_declared[0] += key[1] == STATION_PITCH and key[3] == STATION_YAW
                after_declared[1] += 1
        elif t == "STATUSTEXT":
            text = msg.text
            texts.append((boot_ms / 1000, f"[{src[0]}/{src[1]}] {text}"))
            if src[1] == 191 and "goal reached" in text:
                goal_at = boot_ms / 1000
            if src[1] == 191 and "identification done" in text:
                identified_at = boot_ms / 1000
            if src[1] == 191 and "not ours" in text and declared_at is None:
                declared_at = boot_ms / 1000
        elif t == "NAMED_VALUE_FLOAT" and src[1] == 191:
            name = msg.name
            if name == "lw_phase":
                p = int(round(msg.value))
                if p != phase:
                    phase_log.append((boot_ms / 1000, PHASES.get(p, str(p))))
                phase = p
                if p in (3, 5, 6) and any(x[1] in ("engaging", "flying") for x in phase_log) \
                        and linger_until is None:
                    ending = PHASES[p]
                    if takeover_at is None and station_at is None:
                        break
                    linger_until = boot_ms / 1000 + 5.0
            elif name == "lw_action":
                decisions.append({"t": msg.time_boot_ms / 1000, "action": int(round(msg.value))})
            elif name in ("lw_ix", "lw_iy", "lw_ipsi", "lw_irate", "lw_value") and decisions:
                decisions[-1][name[3:]] = msg.value
            elif name == "lw_wsrc":
                texts.append((boot_ms / 1000, f"lw_wsrc {msg.value}"))
    wall = time.time() - w0
    speedup = None
    if first_seen and boot_ms > first_seen[1]:
        speedup = (boot_ms - first_seen[1]) / 1000 / (time.time() - first_seen[0])
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "track.csv.tmp"), "w") as f:
        f.write("t,x,y,z,vx,vy,vz,yaw_deg,yaw_rate_deg_s\n")
        for r in track:
            f.write(",".join(f"{v:.4f}" for v in r) + "\n")
    os.replace(os.path.join(out, "track.csv.tmp"), os.path.join(out, "track.csv"))
    flown = [r for r in track if armed_at is not None and r[0] >= armed_at]
    heights = [-r[3] for r in flown]
    after_climb = [-r[3] for r in flown if r[0] >= (armed_at or 0) + 30]
    closest = min((math.hypot(r[1] - dest[0], r[2] - dest[1]) for r in track), default=None)
    # Surge over ground along the heading, while cruising (after the climb).
    surges = [r[4] * math.cos(math.radians(r[7])) + r[5] * math.sin(math.radians(r[7]))
              for r in flown if r[0] >= (armed_at or 0) + 30]
    top_rc = sorted(rc_seen.items(), key=lambda kv: -kv[1])[:8]
    summary = {
        "ending": ending,
        "reached": goal_at is not None,
        "vehicle_time_at_end_s": boot_ms / 1000,
        "armed_at_s": armed_at,
        "goal_at_s": goal_at,
        "flight_time_s": (goal_at - armed_at) if goal_at is not None and armed_at is not None else None,
        "decisions": decisions,
        "n_decisions": len(decisions),
        "phases": phase_log,
        "closest_to_destination_m": closest,
        "height_min_max_m": [min(heights), max(heights)] if heights else None,
        "height_after_climb_min_max_m": [min(after_climb), max(after_climb)] if after_climb else None,
        "surge_over_ground_mean_mps": sum(surges) / len(surges) if surges else None,
        "rc_channels_1_4_most_seen": [[list(k), v] for k, v in top_rc],
        "speedup_measured": speedup,
        "takeover": None if takeover_at is None else {
            "radio_switch_at_s": took_over_at,
            "fc_manual_at_s": manual_at,
            "sticks_back_to_radio_at_s": released_at,
            "release_after_manual_s": (released_at - manual_at) if released_at and manual_at else None,
        },
        "station": None if station_at is None else {
            "first_frame_at_s": station_first or None,
            "frames_sent": station_sent,
            "declared_at_s": declared_at,
            "declared_after_s": (declared_at - station_first) if declared_at and station_first else None,
            "reports_after_flying_the_station": after_declared[0],
            "reports_after": after_declared[1],
        },
        "identification_done_at_s": identified_at,
        "wall_s": wall,
        "texts": texts,
    }
    with open(os.path.join(out, "summary.json.tmp"), "w") as f:
        json.dump(summary, f, indent=1)
    os.replace(os.path.join(out, "summary.json.tmp"), os.path.join(out, "summary.json"))
    print(f"ending {ending}; reached {goal_at is not None}; decisions {len(decisions)}; "
          f"flight time {summary['flight_time_s']}; closest {closest}; speed-up {speedup}; wall {wall:.1f} s")
    if takeover_at is not None:
        t = summary["takeover"]
        print(f"takeover: radio switch {t['radio_switch_at_s']}, FC MANUAL {t['fc_manual_at_s']}, "
              f"sticks back to the radio {t['sticks_back_to_radio_at_s']} ({t['release_after_manual_s']} s)")
        ok = ending == "pilot override" and t["release_after_manual_s"] is not None \
            and t["release_after_manual_s"] <= 1.0
        return 0 if ok else 1
    if station_at is not None:
        s = summary["station"]
        print(f"second station: first frame {s['first_frame_at_s']}, {s['frames_sent']} sent; declared "
              f"{s['declared_at_s']} ({s['declared_after_s']} s); after it {s['reports_after_flying_the_station']} "
              f"of {s['reports_after']} reports fly the station's sticks")
        ok = ending == "pilot override" and s["declared_after_s"] is not None and s["declared_after_s"] <= 3.0 \
            and s["reports_after"] > 0 and s["reports_after_flying_the_station"] >= 0.95 * s["reports_after"]
        return 0 if ok else 1
    if identify:
        print(f"identification done at {identified_at} s (armed at {armed_at} s)")
        return 0 if identified_at is not None else 1
    return 0 if goal_at is not None else 1


if __name__ == "__main__":
    sys.exit(main())
