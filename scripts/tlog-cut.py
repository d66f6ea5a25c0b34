#!/usr/bin/env python3
"""Cut a small tlog out of a large one, byte for byte: the records of a few message ids
within a window of the flight controller's clock (ATTITUDE.time_boot_ms), plus every
PARAM_VALUE (the parameters a profile read at start) and the flight controller's HEARTBEAT
last before the window (its mode). Used to keep a real flight's log small enough to commit
(tests/data/ardupilot-blimp-identify.tlog).

    scripts/tlog-cut.py IN.tlog OUT.tlog FROM_S TO_S [MSGID ...]

MSGIDs default to HEARTBEAT (0), PARAM_VALUE (22), ATTITUDE (30), RC_CHANNELS_OVERRIDE (70).
A tlog record is an 8-byte big-endian microsecond stamp and one MAVLink v1 or v2 frame.
"""
import struct
import sys


def records(data):
    i = 0
    while i + 8 < len(data):
        magic = data[i + 8]
        if magic == 0xFE:
            n = 8 + 6 + data[i + 9] + 2
            msgid = data[i + 8 + 5]
            payload = i + 8 + 6
        elif magic == 0xFD:
            signed = data[i + 10] & 1
            n = 8 + 10 + data[i + 9] + 2 + (13 if signed else 0)
            msgid = int.from_bytes(data[i + 8 + 7:i + 8 + 10], "little")
            payload = i + 8 + 10
        else:
            raise SystemExit(f"byte {i + 8}: not a MAVLink frame (magic {magic:#x})")
        yield data[i:i + n], msgid, data[payload:i + n - 2], data[i + 8 + (4 if magic == 0xFE else 6)]
        i += n


def main():
    src, dst, lo, hi = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
    keep = {int(a) for a in sys.argv[5:]} or {0, 22, 30, 70}
    data = open(src, "rb").read()
    t = 0.0
    out, last_heartbeat = [], None
    for rec, msgid, payload, component in records(data):
        if msgid == 30 and len(payload) >= 4:
            t = struct.unpack("<I", payload[:4])[0] / 1000.0
        if msgid == 22 and msgid in keep:
            out.append(rec)
        elif msgid == 0 and component == 1 and t < lo:
            last_heartbeat = rec
        elif msgid in keep and lo <= t <= hi:
            if last_heartbeat is not None:
                out.append(last_heartbeat)
                last_heartbeat = None
            out.append(rec)
    open(dst, "wb").write(b"".join(out))
    print(f"{dst}: {len(out)} records, {sum(map(len, out))} bytes")


main()
