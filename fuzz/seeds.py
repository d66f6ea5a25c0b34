#!/usr/bin/env python3
"""Seed corpora for the frame and ground-station targets, cut from a real tlog
(8-byte big-endian epoch microseconds, then one frame). Run from the repo root:
  python3 fuzz/seeds.py tests/gcs/data/flight-I.tlog
Writes fuzz/corpus/{frame_unsigned,frame_signed,gcs}/seed-*: one frame of each message id
seen, and a few datagrams of several frames. scripts/fuzz-cmin.sh then keeps what adds coverage
(the committed corpora are already minimised runs grown from these seeds)."""
import hashlib, os, sys

def frames(tlog):
    i = 0
    while i + 10 <= len(tlog):
        i += 8
        stx, n = tlog[i], tlog[i + 1]
        if stx == 0xFD:
            total = 10 + n + 2 + (13 if tlog[i + 2] & 1 else 0)
            mid = int.from_bytes(tlog[i + 7:i + 10], "little")
        elif stx == 0xFE:
            total = 6 + n + 2
            mid = tlog[i + 5]
        else:
            raise SystemExit(f"byte {i}: 0x{stx:02x} is not a frame start")
        yield mid, tlog[i:i + total]
        i += total

def signed(f):
    """The v2 frame flagged signed with a blank signature block (the target's fix-up signs it)."""
    if f[0] != 0xFD:
        return None
    return bytes([f[0], f[1], f[2] | 1]) + f[3:] + bytes(13)

def write(target, name, data):
    d = os.path.join("fuzz", "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, f"seed-{name}"), "wb") as out:
        out.write(data)

tlog = open(sys.argv[1], "rb").read()
all_frames = list(frames(tlog))
seen = {}
for mid, f in all_frames:
    seen.setdefault(mid, f)
for mid, f in sorted(seen.items()):
    write("frame_unsigned", f"id{mid}", f)
    s = signed(f)
    if s:
        write("frame_signed", f"id{mid}", s)
    # gcs: selector byte (may change, idle, system 1), then the frame.
    write("gcs", f"id{mid}", bytes([1]) + f)
for k in range(4):
    burst = b"".join(f for _, f in all_frames[k * 40:k * 40 + 8])
    write("frame_unsigned", f"burst{k}", burst)
    write("frame_signed", f"burst{k}", b"".join(signed(f) or b"" for _, f in all_frames[k * 40:k * 40 + 8]))

# Ground-station requests the tlog does not hold: PARAM_SET / PARAM_REQUEST_READ /
# PARAM_REQUEST_LIST / COMMAND_LONG to component 191 and to 0, checksums left zero (the
# target fixes them up).
import struct

def v2(mid, payload, seq=0):
    return bytes([0xFD, len(payload), 0, 0, seq, 255, 190]) + mid.to_bytes(3, "little") + payload + bytes(2)

def name16(s):
    return s.encode().ljust(16, b"\0")

PARAMS = ["LW_RULE", "LW_RATE_SRC", "LW_SP_HZ", "LW_TLM_TMO"]
reqs = []
for comp in (191, 0):
    for p, v in zip(PARAMS, (1.0, 1.0, 20.0, 3.0)):
        reqs.append(v2(23, struct.pack("<fBB16sB", v, 1, comp, name16(p), 9)))
    reqs.append(v2(20, struct.pack("<hBB16s", -1, 1, comp, name16("LW_SP_HZ"))))
    reqs.append(v2(20, struct.pack("<hBB16s", 2, 1, comp, bytes(16))))
    reqs.append(v2(21, struct.pack("<BB", 1, comp)))
    for cmd, p1 in ((300, 0.0), (193, 0.0), (193, 1.0), (400, 1.0)):
        reqs.append(v2(76, struct.pack("<7fHBBB", p1, 0, 0, 0, 0, 0, 0, cmd, 1, comp, 0)))
for k, r in enumerate(reqs):
    for sel in (1, 3, 0):
        write("gcs", f"req{k}-sel{sel}", bytes([sel]) + r)
write("gcs", "all", bytes([1]) + b"".join(reqs))

# Frames of a message id no dialect lists (703710), which the parser frames by length where a
# frame boundary follows: alone, before a heartbeat, before junk, and flagged signed (the
# signed target's fix-up signs it).
UNKNOWN = bytes([0xFD, 4, 0, 0, 7, 1, 1, 0xDE, 0xBC, 0x0A, 1, 2, 3, 4, 0xEF, 0xBE])
HEARTBEAT = v2(0, struct.pack("<IBBBBB", 0, 7, 3, 0, 4, 3))
for name, data in (("unknown", UNKNOWN), ("unknown-hb", UNKNOWN + HEARTBEAT),
                   ("unknown-junk", UNKNOWN + b"\x00" + HEARTBEAT)):
    write("frame_unsigned", name, data)
write("frame_signed", "unknown", signed(UNKNOWN) + signed(HEARTBEAT))
