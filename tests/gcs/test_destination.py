"""The view follows the daemon's destination (a replan switched in: its `replanned: (x, y)`
text and `lw_goal_*` values) in the state, the status, the map and the summary; the summary
refuses a tlog it cannot tell a flight from; the log of events says a repeated value once;
the command line survives `| head` and writes its last map frame on SIGTERM.

The flights are generated: real MAVLink frames from the daemon's and the vehicle's ids,
written as a tlog (8-byte stamp + frame) where the command line reads one."""
import json
import os
import signal
import subprocess
import time

from conftest import gcs_cmd
from test_state import (DAEMON, VEHICLE, Feeder, daemon_hb, decision, heartbeat, nvf, position,
                        small_map, small_map_doc, text)

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from leeway_gcs import status, summary
from leeway_gcs.state import GcsState

#: The small map's mission destination is (5, 5), cell (0, 0); the replan's is (25, 35), in
#: cell (2, 3).
NEW = (25.0, 35.0)


def replan(feed, t_ms, xy=NEW):
    """A replan switched in, as the daemon says it: the text, then its five values."""
    events = feed(DAEMON, text("replanned: (%.0f, %.0f) 38 ms, 71 sweeps, V 0.62" % xy))
    for name, v in zip(("lw_rp_ms", "lw_rp_swp", "lw_rp_val", "lw_goal_x", "lw_goal_y"),
                       (38.0, 71.0, 0.62, xy[0], xy[1])):
        events += feed(DAEMON, nvf(t_ms, name, v), dt=0.001)
    return events


def fly_with_a_replan(feed):
    """Flying north-east from (35, 5); replanned at t=12 s to NEW; NEW's cell entered at
    t=42 s; positions go on after (the view must stop the track there)."""
    feed(VEHICLE, heartbeat())
    feed(DAEMON, daemon_hb())
    feed(DAEMON, text("flying"))
    feed(VEHICLE, position(2000, 35.0, 5.0))
    decision(feed, 2000, 0, [3, 0, 1, 0])
    feed(VEHICLE, position(12000, 30.0, 10.0))
    ev = replan(feed, 12000)
    feed(VEHICLE, position(22000, 30.0, 20.0))
    feed(VEHICLE, position(32000, 30.0, 30.0))
    feed(VEHICLE, position(42000, 25.0, 35.0))  # NEW's cell: the track ends here
    feed(VEHICLE, position(52000, 25.0, 39.0))
    feed(DAEMON, text("goal reached", mavlink.MAV_SEVERITY_NOTICE))
    return ev


def test_a_replan_moves_the_destination_the_goal_cell_and_the_summary():
    s = GcsState(small_map())
    feed = Feeder(s)
    assert s.destination() == (5.0, 5.0) and s.goal_cell() == (0, 0)
    ev = fly_with_a_replan(feed)
    # The text and the values are one switch, said once.
    assert ev.count("destination") == 1
    assert s.destination() == NEW and s.goal_cell() == (2, 3)
    assert s.destinations() == [(5.0, 5.0), NEW]
    f = s.flight_summary()
    assert s.reached and f["track_points"] == 5, s.track
    assert abs(f["flight_time_s"] - 40.0) < 1e-9
    # Judged against the destination in force: reached, not "closest 26.7 m" from the old.
    assert f["closest_m"] == 0.0
    assert summary.text(s).splitlines()[:3] == [
        "result       REACHED the destination",
        "destination  (25, 35) m, replanned 1 time in flight (before: (5, 5))",
        "ending       goal reached",
    ]
    lines = status.lines(s)
    assert "destination  (25, 35) m, replanned (was (5, 5))" in lines, lines
    assert status.event_lines(s, ["destination"], prefix="") == [
        "destination (25, 35) m, replanned (was (5, 5))"]


def test_the_predicted_end_names_the_new_goal():
    s = GcsState(small_map())
    feed = Feeder(s)
    feed(DAEMON, text("flying"))
    replan(feed, 1000, (15.0, 5.0))
    feed(VEHICLE, position(2000, 35.0, 5.0))
    # From (25, 5): +10 m north (the table) - 20 m (df T) ends at (15, 5), in the new goal's
    # cell (1, 0): the map names it the goal, as the daemon does.
    feed(VEHICLE, position(2000, 25.0, 5.0))
    decision(feed, 2000, 0, [2, 0, 1, 0], df=(-1.0, 0.0), predicted=[1, -1, -1, -1, -1])
    assert s.decisions[-1].predicted == ((15.0, 5.0), "goal")


def test_values_are_logged_on_change_and_lw_phase_names_the_phase_before_start():
    s = GcsState()
    feed = Feeder(s)
    feed(DAEMON, daemon_hb())
    lines = []
    for _ in range(3):
        lines += status.event_lines(s, feed(DAEMON, nvf(1000, "lw_phase", 0.0)))
        lines += status.event_lines(s, feed(DAEMON, nvf(1000, "lw_lw_spd", 0.4012)))
    lines += status.event_lines(s, feed(DAEMON, nvf(2000, "lw_lw_spd", 0.4521)))
    # lw_phase is the phase line (once), the learned wind a line per change.
    assert lines == ["leeway: phase idle (waiting for start (lw_phase 0))",
                     "leeway: lw_lw_spd = 0.401", "leeway: lw_lw_spd = 0.452"], lines
    assert "phase        waiting for start (lw_phase 0)" in status.lines(s)
    # The text of a phase wins over a value of the same phase; a value of another phase
    # (a station that missed the text) moves it.
    feed(DAEMON, text("flying"))
    assert feed(DAEMON, nvf(3000, "lw_phase", 2.0)).count("phase") == 0
    assert s.phase_text == "flying"
    feed(DAEMON, text("goal reached", mavlink.MAV_SEVERITY_NOTICE))
    assert feed(DAEMON, nvf(4000, "lw_phase", 3.0)).count("phase") == 0
    assert s.phase == "goal"


def test_the_map_draws_the_new_destination_and_fades_the_old(tmp_path):
    from leeway_gcs.mapview import MapView

    s = GcsState(small_map())
    fly_with_a_replan(Feeder(s))
    view = MapView(s.map)
    view.update(s)
    assert list(view.dest_ring.get_data()[0]) == [NEW[1]] and list(view.dest_ring.get_data()[1]) == [NEW[0]]
    assert list(view.old_dest.get_data()[0]) == [5.0] and list(view.old_dest.get_data()[1]) == [5.0]
    assert view.goal_cell.get_xy() == (30.0, 20.0)
    view.save(str(tmp_path / "map.png"))
    assert (tmp_path / "map.png").stat().st_size > 1000


# ----- the command line, on generated tlogs -------------------------------------------------
def write_tlog(path, frames):
    """(src, message) pairs as a tlog, one second of stamps apart from 1.7e9 s."""
    with open(path, "wb") as out:
        for k, (src, msg) in enumerate(frames):
            tx = mavlink.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
            out.write(int((1.7e9 + k) * 1e6).to_bytes(8, "big") + msg.pack(tx))


class Recorder:
    """A `feed` that records the frames instead (the same calls as Feeder)."""

    def __init__(self):
        self.frames = []

    def __call__(self, src, msg, dt=0.1):
        self.frames.append((src, msg))
        return []


def run_gcs(args, **kw):
    return subprocess.run([gcs_cmd()] + [str(a) for a in args], capture_output=True, text=True,
                          timeout=120, **kw)


def test_summary_judges_a_replanned_flight_by_its_new_destination(tmp_path):
    rec = Recorder()
    fly_with_a_replan(rec)
    tlog = tmp_path / "replanned.tlog"
    write_tlog(tlog, rec.frames)
    doc = tmp_path / "map.json"
    doc.write_text(json.dumps(small_map_doc()))
    r = run_gcs(["summary", tlog, "--map-data", doc])
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [
        "result       REACHED the destination",
        "destination  (25, 35) m, replanned 1 time in flight (before: (5, 5))",
        "ending       goal reached",
        "flight time  40 s (vehicle time)",
        "closest      0.0 m from the destination",
        "min height   3.00 m above ground",
        "flown        34 m over ground, 1 decisions",
    ], r.stdout


def test_summary_refuses_what_it_cannot_tell_a_flight_from(tmp_path):
    doc = tmp_path / "map.json"
    doc.write_text(json.dumps(small_map_doc()))
    # The flight-controller link only, as a daemon's tlog was before it recorded what it
    # publishes: the vehicle's telemetry and the daemon's setpoints.
    sp = mavlink.MAVLink_set_position_target_local_ned_message(
        2000, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, 0x0DE7, 0, 0, -5, 0.5, 0, 0, 0, 0, 0, 0, 0.01)
    fc_only = tmp_path / "fc-only.tlog"
    write_tlog(fc_only, [(VEHICLE, heartbeat()), (VEHICLE, position(1000, 35.0, 5.0)),
                         (DAEMON, sp), (VEHICLE, position(2000, 34.0, 5.0))])
    r = run_gcs(["summary", fc_only, "--map-data", doc])
    assert r.returncode == 1 and r.stdout == "", r
    assert "no decision and no text" in r.stderr and "leeway-gcs --tlog" in r.stderr, r.stderr
    # No daemon at all.
    vehicle_only = tmp_path / "vehicle.tlog"
    write_tlog(vehicle_only, [(VEHICLE, heartbeat()), (VEHICLE, position(1000, 35.0, 5.0))])
    r = run_gcs(["summary", vehicle_only, "--map-data", doc])
    assert r.returncode == 1 and "no message from the leeway daemon (component 191)" in r.stderr
    # The daemon, but never flying.
    idle = tmp_path / "idle.tlog"
    write_tlog(idle, [(VEHICLE, heartbeat()), (DAEMON, daemon_hb()), (DAEMON, text("waiting for start"))])
    r = run_gcs(["summary", idle, "--map-data", doc])
    assert r.returncode == 1 and "never said 'flying'" in r.stderr, r.stderr


def test_piped_into_head_it_stops_quietly(tmp_path):
    rec = Recorder()
    for _ in range(200):
        fly_with_a_replan(rec)
    tlog = tmp_path / "long.tlog"
    write_tlog(tlog, rec.frames)
    p = subprocess.Popen("%s replay %s --speed 0 --json | head -1" % (gcs_cmd(), tlog), shell=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = p.communicate(timeout=120)
    assert out.startswith("{") and len(out.splitlines()) == 1
    assert "Traceback" not in err and "BrokenPipe" not in err, err


def test_sigterm_writes_the_last_map_frame(tmp_path):
    doc = tmp_path / "map.json"
    doc.write_text(json.dumps(small_map_doc()))
    png = tmp_path / "png"
    # Nobody at that address: the view waits (and draws nothing) until stopped.
    p = subprocess.Popen([gcs_cmd(), "--connect", "udpout:127.0.0.1:9", "--map-data", str(doc),
                          "--png-every", "1", "--png-dir", str(png), "--json"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Wait (bounded) until its link is open (its views are made before it): a SIGTERM
        # while Python still starts would end it before it could draw anything.
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not _has_socket(p.pid):
            time.sleep(0.1)
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=10)
    assert p.returncode == 128 + signal.SIGTERM, (p.returncode, err)
    assert (png / "map-final.png").exists(), (os.listdir(tmp_path), err)
    assert json.loads(out.splitlines()[-1])["events"] == ["final"], out


def _has_socket(pid):
    """Whether the process has a socket open (its link)."""
    fds = "/proc/%d/fd" % pid
    for fd in os.listdir(fds):
        try:
            if os.readlink(os.path.join(fds, fd)).startswith("socket:"):
                return True
        except OSError:
            pass
    return False
