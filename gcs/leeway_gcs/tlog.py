"""Reading tlogs (each frame stamped with its arrival time, as MAVProxy, pymavlink and
`leeway-gcs --tlog` write them) for replay and summary.

A ground station's tlog (MAVProxy's, or `leeway-gcs --tlog`) holds what the daemon published
(decisions, STATUSTEXTs) and the vehicle telemetry it forwarded. The daemon's own `--tlog`
records its flight-controller link only: vehicle telemetry and setpoints, no decisions; a
replay of it shows the track and the vehicle, and says that it saw no decisions.
"""
import os
import time

from pymavlink import mavutil


class TlogError(Exception):
    pass


def messages(path):
    """(timestamp, message) of every decodable message of the tlog, in order."""
    if not os.path.isfile(path):
        raise TlogError("no tlog at %s" % path)
    os.environ.setdefault("MAVLINK20", "1")
    log = mavutil.mavlink_connection(path, notimestamps=False, dialect="ardupilotmega")
    try:
        while True:
            m = log.recv_match()
            if m is None:
                return
            if m.get_type() == "BAD_DATA":
                continue
            yield getattr(m, "_timestamp", 0.0), m
    finally:
        log.close()


def replay(path, state, speed=1.0, on_events=None, sleep=time.sleep, clock=time.monotonic):
    """Feed every message of the tlog to `state`, paced at `speed` times the recorded rate
    (`speed <= 0` or infinite: as fast as possible); `on_events(events)` after each message
    that caused any. Returns the number of messages fed."""
    n = 0
    t0 = w0 = None
    paced = speed > 0 and speed != float("inf")
    for ts, m in messages(path):
        if paced:
            if t0 is None:
                t0, w0 = ts, clock()
            wait = (ts - t0) / speed - (clock() - w0)
            if wait > 0:
                sleep(wait)
        events = state.feed(m, ts)
        n += 1
        if events and on_events is not None:
            on_events(events)
    return n
