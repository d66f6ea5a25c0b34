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

# ---- 1. first contact
until(lambda: st["mode"] is not None, 60, "first heartbeat"); hb()
# ---- 2. streams
ids = {"LOCAL_POSITION_NED": 32, "ATTITUDE": 30, "GLOBAL_POSITION_INT": 33, "GPS_GLOBAL_ORIGIN": 49,
       "HOME_POSITION": 242, "WIND": 168, "RC_CHANNELS": 65, "SYS_STATUS": 1, "EKF_STATUS_REPORT": 193, "SYSTEM_TIME": 2}
for name, i in ids.items():
    r = cmd(511, i, 100000 if i not in (49, 242) else 1000000)
    out(f"SET_MESSAGE_INTERVAL {name}({i}) -> result {r}")
for i in (49, 242):  # one-shot request too
    r = cmd(512, i); out(f"REQUEST_MESSAGE {i} -> {r}")
names = ["MAV_GCS_SYSID", "SYSID_MYGCS", "MAV_GCS_SYSID_HI", "SYSID_THISMAV", "RC_OVERRIDE_TIME", "RC_OPTIONS",
         "MAX_VEL_XY", "MAX_VEL_YAW", "MAX_VEL_Z", "SIMPLE_MODE", "RCMAP_ROLL", "RCMAP_PITCH", "RCMAP_THROTTLE",
         "RCMAP_YAW", "FLTMODE_CH", "ARMING_CHECK", "ARMING_SKIPCHK", "FS_THR_ENABLE", "FS_THR_VALUE", "FS_GCS_ENABLE", "DIS_MASK",
         "SIM_WIND_SPD", "SIM_RC_FAIL", "AHRS_EKF_TYPE", "ARSPD_TYPE"]
for ch in range(1, 5):
    names += [f"RC{ch}_MIN", f"RC{ch}_MAX", f"RC{ch}_TRIM", f"RC{ch}_DZ", f"RC{ch}_REVERSED"]
P = {}
for n in names:
    P[n] = param(n)
out("PARAMS", json.dumps(P))
c0 = dict(st["counts"]); s0 = st["boot_ms"]
sim_wait(20, hb)
rates = {k: (st["counts"].get(k, 0) - c0.get(k, 0)) / ((st["boot_ms"] - s0) / 1000) for k in ids}
out("RATES (msgs per sim s)", json.dumps({k: round(v, 2) for k, v in rates.items()}))
out("FIRST SEEN (sim ms)", json.dumps(st["first"]))
if st["rc"]: r = st["rc"]; out("RC_CHANNELS seen by FC (no override):", r.chancount, [getattr(r, f'chan{i}_raw') for i in range(1, 9)], "rssi", r.rssi)
# ---- 3. EKF position
until(lambda: any("using GPS" in t for _, t in st["texts"]), 120, "EKF using GPS")
until(lambda: st["lpn"] is not None, 60, "LOCAL_POSITION_NED present")
out("time to EKF GPS (sim s):", [b / 1000 for b, t in st["texts"] if "using GPS" in t], "first LPN sim ms", st["first"].get("LOCAL_POSITION_NED"), "first GPS_GLOBAL_ORIGIN", st["first"].get("GPS_GLOBAL_ORIGIN"), "HOME", st["first"].get("HOME_POSITION"))
# ---- 4. mode / arm with default checks
out("DO_SET_MODE VELOCITY while disarmed ->", cmd(176, 1, 2)); sim_wait(1, hb)
out("DO_SET_MODE 7 (nonexistent) ->", cmd(176, 1, 7)); sim_wait(1, hb)
out("ARM with ARMING_CHECK", P.get("ARMING_CHECK"), "->", cmd(400, 1)); sim_wait(2, hb)
if not st["armed"]:
    out("set ARMING_CHECK 0 ->", param_set("ARMING_CHECK", 0))
    out("ARM with ARMING_CHECK 0 ->", cmd(400, 1)); sim_wait(2, hb)
out("armed", st["armed"], "mode", st["mode"])
out("DO_SET_MODE VELOCITY armed ->", cmd(176, 1, 2)); sim_wait(2, hb)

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

settle(10)
out("RC_CHANNELS at neutral override:", [getattr(st["rc"], f'chan{i}_raw') for i in range(1, 9)] if st["rc"] else None)
step(2, 2000, 25, "pitch2000 from sysid 200 (not GCS)", sysid=200); settle(10)
results = []
for pwm in (1600, 1800, 2000, 1000):
    results.append(step(2, pwm, 40, f"pitch{pwm}")[0]); settle(20)
for pwm in (1520, 1550):
    results.append(step(2, pwm, 30, f"pitch{pwm} (deadzone?)")[0]); settle(10)
for pwm in (1600, 1800, 2000, 1000):
    results.append(step(4, pwm, 30, f"yaw{pwm}")[0]); settle(15)
for pwm in (1800, 2000, 1200):
    results.append(step(3, pwm, 20, f"thr{pwm}")[0]); settle(15)
# ---- override lapse: hold pitch 2000 then stop sending, watch RC_CHANNELS chan2 revert
step(2, 2000, 20, "pitch2000 before lapse")
t_stop = st["boot_ms"]; lapse = None; n = 0
last = [0]
def cb2():
    if time.time() - last[0] > 0.5: hb(); last[0] = time.time()
while st["boot_ms"] - t_stop < 15000 and n < 100000:
    pump(0.005); cb2(); n += 1
    if st["rc"] and st["rc"].chan2_raw != 2000 and lapse is None and st["rc"].time_boot_ms > t_stop:
        lapse = (st["rc"].time_boot_ms - t_stop) / 1000; out("override lapsed: chan2 now", st["rc"].chan2_raw, "after sim s", lapse)
out("OVERRIDE LAPSE sim s", lapse)
settle(10)
# ---- pilot takeover from GCS 255: mode change to LOITER then MANUAL
out("pilot DO_SET_MODE LOITER ->", cmd(176, 1, 3)); sim_wait(3, hb)
out("pilot DO_SET_MODE MANUAL ->", cmd(176, 1, 1)); sim_wait(3, hb)
out("DISARM ->", cmd(400, 0)); sim_wait(3, hb)
out("COUNTS", json.dumps(st["counts"]))
out("DONE")
