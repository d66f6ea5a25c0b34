#!/usr/bin/env python3
"""Probe ArduPilot Blimp SITL: params, streams, arming, modes, RC override scaling/lapse.
Run: MAVLINK20=1 python probe.py PORT  (SITL started with --serial0 udpclient:127.0.0.1:PORT)"""
import os, sys, time, math, json
os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil
PORT = int(sys.argv[1]); WALL_LIMIT = float(sys.argv[2]) if len(sys.argv) > 2 else 900
T0 = time.time()
m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{PORT}", source_system=255, source_component=190, dialect="ardupilotmega")
L = m.mav
st = dict(boot_ms=0, mode=None, armed=None, lpn=None, att=None, rc=None, texts=[], counts={}, first={})
def out(*a):
    print(f"[wall {time.time()-T0:6.1f} sim {st['boot_ms']/1000:7.1f}]", *a, flush=True)
def pump(timeout=0.01):
    msg = m.recv_match(blocking=True, timeout=timeout)
    while msg is not None:
        handle(msg); msg = m.recv_match(blocking=False)
def handle(msg):
    t = msg.get_type()
    if t == "BAD_DATA": return
    st["counts"][t] = st["counts"].get(t, 0) + 1
    if hasattr(msg, "time_boot_ms"): st["boot_ms"] = max(st["boot_ms"], msg.time_boot_ms)
    if t not in st["first"]: st["first"][t] = st["boot_ms"]
    if t == "HEARTBEAT" and msg.get_srcSystem() == 1 and msg.get_srcComponent() == 1:
        armed = bool(msg.base_mode & 128)
        if (msg.custom_mode, armed) != (st["mode"], st["armed"]):
            out(f"HEARTBEAT type={msg.type} ap={msg.autopilot} base_mode={msg.base_mode} custom_mode={msg.custom_mode} system_status={msg.system_status} armed={armed}")
        st["mode"], st["armed"] = msg.custom_mode, armed
    elif t == "STATUSTEXT":
        st["texts"].append((st["boot_ms"], msg.text)); out("STATUSTEXT", msg.severity, msg.text)
    elif t == "LOCAL_POSITION_NED": st["lpn"] = msg
    elif t == "ATTITUDE": st["att"] = msg
    elif t == "RC_CHANNELS": st["rc"] = msg
    elif t == "COMMAND_ACK": st.setdefault("acks", []).append(msg); out(f"COMMAND_ACK cmd={msg.command} result={msg.result}")
    elif t == "PARAM_VALUE": st.setdefault("params", {})[msg.param_id] = msg.param_value
    if time.time() - T0 > WALL_LIMIT: out("wall limit"); sys.exit(3)
def sim_wait(sec, every=None):
    end = st["boot_ms"] + sec * 1000; n = 0; wend = time.time() + sec / float(os.environ.get("SPEEDUP", "20")) * 4 + 2
    while st["boot_ms"] < end and n < 200000 and time.time() < wend:
        pump(0.005); n += 1
        if every: every()
SPEEDUP = float(os.environ.get("SPEEDUP", "20"))
def until(pred, sim_sec, label):
    end = st["boot_ms"] + sim_sec * 1000; n = 0; wend = time.time() + sim_sec / SPEEDUP * 4 + 2
    while st["boot_ms"] < end and n < 200000 and time.time() < wend:
        pump(0.01); n += 1
        if pred(): out("OK", label); return True
    out("TIMEOUT", label); return False
def cmd(c, *p):
    p = list(p) + [0] * (7 - len(p))
    st["acks"] = []
    L.command_long_send(1, 1, c, 0, *p)
    until(lambda: any(a.command == c for a in st.get("acks", [])), 10, f"ack {c}")
    a = [a for a in st.get("acks", []) if a.command == c]
    return a[0].result if a else None
def param(name):
    st.setdefault("params", {}).pop(name, None)
    for _ in range(3):
        L.param_request_read_send(1, 1, name.encode(), -1)
        if until(lambda: name in st["params"], 3, f"param {name}"): return st["params"][name]
    return None
def param_set(name, v):
    st.setdefault("params", {}).pop(name, None)
    L.param_set_send(1, 1, name.encode(), float(v), mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
    until(lambda: name in st["params"], 5, f"set {name}={v}")
    return st["params"].get(name)

sysid_for_override = 255
rc = [0] * 8  # 0 = no change for ch1-8 in MAVLink
last_send = [0.0]
def send_rc(force=False):
    if force or time.time() - last_send[0] > 0.02:
        L.srcSystem = sysid_for_override
        L.rc_channels_override_send(1, 1, *rc)
        L.srcSystem = 255
        last_send[0] = time.time()
def hb():
    L.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)

def body_vel():
    a, p = st["att"], st["lpn"]
    c, s = math.cos(a.yaw), math.sin(a.yaw)
    return p.vx * c + p.vy * s, -p.vx * s + p.vy * c, p.vz, a.yawspeed
def step(chan, pwm, hold, label, sysid=255):
    """Hold override ch=pwm for `hold` sim s, sample body velocities; return series."""
    global sysid_for_override
    sysid_for_override = sysid
    rc[:] = [1500, 1500, 1500, 1500, 0, 0, 0, 0]; rc[chan - 1] = pwm
    series = []; t0 = st["boot_ms"]; last = [0]
    def cb():
        send_rc(); 
        if time.time() - last[0] > 0.5: hb(); last[0] = time.time()
        if st["lpn"] and st["att"] and (not series or st["boot_ms"] - series[-1][0] >= 200):
            fwd, right, down, yr = body_vel()
            rcv = [getattr(st["rc"], f"chan{i}_raw") for i in range(1, 5)] if st["rc"] else None
            series.append((st["boot_ms"], fwd, right, down, yr, st["lpn"].z, rcv))
    sim_wait(hold, cb)
    sysid_for_override = 255
    tail = [s for s in series if s[0] - t0 >= (hold - 10) * 1000]
    mean = lambda k: sum(s[k] for s in tail) / max(1, len(tail))
    res = dict(label=label, ch=chan, pwm=pwm, sysid=sysid, fwd=mean(1), right=mean(2), down=mean(3), yawrate=mean(4),
               rc_seen=series[-1][6] if series else None)
    # lag: time to 63% of the steady value on the driven axis
    k = {2: 1, 1: 2, 3: 3, 4: 4}[chan]; ss = mean(k)
    t63 = next(((s[0] - t0) / 1000 for s in series if abs(ss) > 1e-3 and s[k] / ss >= 0.63), None)
    t90 = next(((s[0] - t0) / 1000 for s in series if abs(ss) > 1e-3 and s[k] / ss >= 0.9), None)
    res.update(t63=t63, t90=t90)
    out("STEP", json.dumps({k2: (round(v, 4) if isinstance(v, float) else v) for k2, v in res.items()}))
    return res, series
def settle(sec=15):
    step(1, 1500, sec, "neutral")


import socket
until(lambda: st["mode"] is not None, 60, "first heartbeat"); hb()
for i in (32, 30, 65, 2, 1):
    cmd(511, i, 100000)
for n in ("MAV_SYSID", "RC_FS_TIMEOUT", "FS_OPTIONS", "FS_EKF_ACTION", "SIM_RC_FAIL", "RC_PROTOCOLS"):
    out("param", n, param(n))
until(lambda: any("EKF3 IMU0 is using GPS" in t for _, t in st["texts"]), 120, "EKF using GPS")
until(lambda: st["lpn"] is not None, 30, "LPN")
out("ARM ->", cmd(400, 1)); sim_wait(1, hb)
out("VELOCITY ->", cmd(176, 1, 2)); sim_wait(1, hb)
settle(5)
# A. pilot radio mode switch while the companion overrides ch1-4: send RC pulses to the SITL RC port
rcsock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
import struct
RCPORT = int(os.environ.get("RCPORT", "5571"))
pilot = [1500, 1500, 1500, 1500, 1700, 1500, 1500, 1500]
def cb_pilot():
    send_rc(); rcsock.sendto(struct.pack("<8H", *pilot), ("127.0.0.1", RCPORT))
    hb()
rc[:] = [1500, 2000, 1500, 1500, 0, 0, 0, 0]
t0 = st["boot_ms"]
until(lambda: (cb_pilot() or True) and st["mode"] != 2, 20, "pilot radio ch5=1700 changes mode")
out("mode now", st["mode"], "after sim s", (st["boot_ms"] - t0) / 1000, "RC_CHANNELS", [getattr(st["rc"], f"chan{i}_raw") for i in range(1, 9)])
# back to VELOCITY (pilot's own GCS decision in this test), pilot radio ch5 back to 1500? (1500 -> LOITER slot)
out("VELOCITY again ->", cmd(176, 1, 2)); sim_wait(2, hb)
out("mode", st["mode"])
# B. pilot GCS (also sysid 255) overrides pitch 1000 while the companion sends 2000: who wins?
mix = []
def cb_mix():
    global sysid_for_override
    rc[:] = [1500, 2000, 1500, 1500, 0, 0, 0, 0]; send_rc(True)
    L.rc_channels_override_send(1, 1, 0, 1000, 0, 0, 0, 0, 0, 0)  # "pilot": same sysid 255, ch2 only
    if st["rc"]: mix.append(st["rc"].chan2_raw)
    time.sleep(0.01)
sim_wait(10, cb_mix)
out("two overriders on sysid 255: chan2 values seen", sorted(set(mix))[:10], "fraction 1000:", round(mix.count(1000) / max(1, len(mix)), 2))
settle(5)
# C. radio loss with overrides running: SIM_RC_FAIL=1 (no pulses)
out("SIM_RC_FAIL=1 ->", param_set("SIM_RC_FAIL", 1))
r, _ = step(2, 2000, 20, "pitch2000 with SIM_RC_FAIL=1 (overrides only)")
out("mode", st["mode"], "armed", st["armed"])
# D. stop overrides with no radio: failsafe?
t_stop = st["boot_ms"]; n = 0
m0 = st["mode"]
while st["boot_ms"] - t_stop < 15000 and n < 100000:
    pump(0.01); n += 1
    if n % 20 == 0: hb()
out("after stopping overrides with no radio: mode", st["mode"], "armed", st["armed"])
out("texts after stop", [(b / 1000, t) for b, t in st["texts"] if b >= t_stop])
out("DISARM ->", cmd(400, 0)); sim_wait(2, hb)
out("DONE")
