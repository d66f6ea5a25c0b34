"""Writes tests/data/signing-vectors.json: MAVLink 2 frames signed by pymavlink (an implementation
leeway does not share code with), for tests/link_signing.rs to check its signature arithmetic
against. Re-run with the venv's python (tests/pyenv.sh prints it) after a pymavlink upgrade:

    $(tests/pyenv.sh) tests/gcs/make_signing_vectors.py
"""
import json
import os
import sys

os.environ["MAVLINK20"] = "1"
import pymavlink  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402


class Sink:
    def __init__(self):
        self.frames = []

    def write(self, b):
        self.frames.append(bytes(b))


def frames(key, link_id, timestamp, sysid, compid):
    sink = Sink()
    mav = mavlink2.MAVLink(sink, srcSystem=sysid, srcComponent=compid)
    mav.signing.secret_key = key
    mav.signing.link_id = link_id
    mav.signing.timestamp = timestamp
    mav.signing.sign_outgoing = True
    mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    mav.command_long_send(1, 191, mavlink2.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
    mav.named_value_float_send(123456, b"lw_value", 3.25)
    return sink.frames


def main():
    out = []
    cases = [
        (bytes(range(32)), 0, 0x0000_1234_5678, 255, 190),
        (bytes([0xA5] * 32), 7, 0x7FFF_FFFF_FF00, 245, 158),
        (bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c" * 2), 255, 1, 1, 191),
    ]
    for key, link_id, timestamp, sysid, compid in cases:
        for i, f in enumerate(frames(key, link_id, timestamp, sysid, compid)):
            out.append(
                {
                    "key_hex": key.hex(),
                    "link_id": link_id,
                    "timestamp": timestamp + i,
                    "frame_hex": f.hex(),
                }
            )
    path = os.path.join(os.path.dirname(__file__), "..", "data", "signing-vectors.json")
    text = json.dumps({"generator": "pymavlink " + pymavlink.__version__ + " (tests/gcs/make_signing_vectors.py)", "vectors": out}, indent=1)
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        fh.write(text + "\n")
    os.replace(tmp, path)
    print(f"{len(out)} vectors -> {os.path.normpath(path)}", file=sys.stderr)


if __name__ == "__main__":
    main()
