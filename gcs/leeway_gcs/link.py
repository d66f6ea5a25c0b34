"""The edge: a pymavlink connection to the daemon's ground-station port, signing, heartbeats,
the three commands, and an optional tlog of everything received (each message's bytes after
its arrival time, big-endian microseconds since 1970: the format pymavlink and MAVProxy
write, so `leeway-gcs replay` reads either)."""
import os
import socket
import struct
import time

os.environ.setdefault("MAVLINK20", "1")  # signing needs MAVLink 2; set before pymavlink loads

from pymavlink import mavutil  # noqa: E402

from . import schema as sch  # noqa: E402

mavlink = mavutil.mavlink

#: Our identity: a ground station (system 255, component MAV_COMP_ID_MISSIONPLANNER).
SOURCE_SYSTEM = 255
SOURCE_COMPONENT = 190
HEARTBEAT_S = 0.5
RCVBUF = 4 << 20


class SigningKeyError(Exception):
    pass


def read_key(path):
    """A signing key file as the daemon takes it: 32 raw bytes or 64 hex digits."""
    try:
        raw = open(path, "rb").read()
    except OSError as e:
        raise SigningKeyError("signing key %s: %s" % (path, e)) from e
    text = raw.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    if len(raw) == 32:
        return raw
    raise SigningKeyError(
        "signing key %s: %d bytes, expected 32 raw bytes or 64 hex digits" % (path, len(raw))
    )


def command_args(verb):
    c = sch.COMMANDS[verb]
    return c["command"], c["param1"]


class Link:
    def __init__(self, url, key=None, tlog=None, source_system=SOURCE_SYSTEM,
                 source_component=SOURCE_COMPONENT):
        self.conn = mavutil.mavlink_connection(
            url, source_system=source_system, source_component=source_component
        )
        # A roomy receive buffer, so that a burst (a SITL faster than real time, a busy
        # machine) waits in the kernel instead of being dropped (capped by net.core.rmem_max).
        sock = getattr(self.conn, "port", None)
        if isinstance(sock, socket.socket):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF)
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True)
        # pymavlink's own logfile is not written for UDP links: we write the tlog ourselves.
        self.tlog = open(tlog, "wb") if tlog else None
        self.last_hb = None

    def heartbeat(self, now=None):
        """Say hello (the daemon routes only to ground stations it hears) when due."""
        now = time.monotonic() if now is None else now
        if self.last_hb is None or now - self.last_hb >= HEARTBEAT_S:
            self.conn.mav.heartbeat_send(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
            )
            self.last_hb = now

    def send(self, verb, target_system=1):
        cmd, p1 = command_args(verb)
        self.conn.mav.command_long_send(target_system, sch.COMPONENT, cmd, 0, p1, 0, 0, 0, 0, 0, 0)

    def recv(self, timeout):
        m = self.conn.recv_match(blocking=True, timeout=timeout)
        if m is not None and self.tlog is not None and m.get_type() != "BAD_DATA":
            self.tlog.write(struct.pack(">Q", int(time.time() * 1.0e6)) + m.get_msgbuf())
        return m

    def close(self):
        if self.tlog is not None:
            self.tlog.close()
        self.conn.close()
