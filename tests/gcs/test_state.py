"""The pure state model, fed real MAVLink frames (encoded with the sender's ids and decoded
again, as on the wire): phases, decisions, answers, unknown names shown generically, the
track and summary rules of `leeway demo`, and the status text."""
import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from leeway_gcs import mapdata, status, summary  # noqa: E402
from leeway_gcs.state import GcsState  # noqa: E402

VEHICLE = (1, 1)
DAEMON = (1, 191)


def wire(src, msg):
    """`msg` as it arrives from `src`: packed by a sender with those ids, then parsed."""
    tx = mavlink.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    rx = mavlink.MAVLink(None)
    out = rx.parse_buffer(msg.pack(tx))
    assert out and len(out) == 1
    return out[0]


class Feeder:
    def __init__(self, state):
        self.state = state
        self.now = 100.0

    def __call__(self, src, msg, dt=0.1):
        self.now += dt
        return self.state.feed(wire(src, msg), self.now)


def heartbeat(armed=False, status=mavlink.MAV_STATE_ACTIVE, mode=3):
    base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_AIRSHIP, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base, mode, status, 3)


def daemon_hb():
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
        mavlink.MAV_STATE_ACTIVE, 3)


def text(t, sev=mavlink.MAV_SEVERITY_INFO):
    return mavlink.MAVLink_statustext_message(sev, t.encode())


def nvf(t_ms, name, v):
    return mavlink.MAVLink_named_value_float_message(t_ms, name.encode(), v)


def position(t_ms, x, y, z=-5.0):
    return mavlink.MAVLink_local_position_ned_message(t_ms, x, y, z, 0, 0, 0)


def decision(feed, t_ms, action, cell, df=(0.0, 0.0), value=0.5, predicted=None):
    """The daemon's NAMED_VALUE_FLOATs of one decision; `predicted` is its s'_e as
    [lw_pcls, ix, iy, ipsi, irate] (default: the measured cell itself)."""
    predicted = [0] + list(cell) if predicted is None else predicted
    vals = [action, value, df[0], df[1]] + list(cell) + list(predicted)
    names = ["lw_action", "lw_value", "lw_df_x", "lw_df_y", "lw_ix", "lw_iy", "lw_ipsi", "lw_irate",
             "lw_pcls", "lw_pix", "lw_piy", "lw_pipsi", "lw_pirate"]
    events = []
    for n, v in zip(names, vals):
        events += feed(DAEMON, nvf(t_ms, n, v), dt=0.001)
    return events


def small_map():
    """A 4 x 4 cell map of 10 m cells over [0, 40) x [0, 40), flat ground at 2 m, goal cell
    (0, 0), one blocked cell (3, 3); each action moves +10 m north from any state."""
    return mapdata.MapData(small_map_doc())


def small_map_doc():
    """The map document of `small_map`."""
    nx = ny = 4
    npsi, nrate = 2, 1
    n = nx * ny * npsi * nrate
    return {
        "format": "leeway-map", "version": 1, "mission": "small",
        "grid": {"x": {"lo": 0, "hi": 40, "n": nx}, "y": {"lo": 0, "hi": 40, "n": ny},
                 "psi": {"lo": 0, "hi": 360, "n": npsi}, "rate": {"lo": -1, "hi": 1, "n": nrate}},
        "period_s": 20.0, "destination": [5.0, 5.0], "goal_cell": [0, 0],
        "starts": [{"name": "I", "x": 35, "y": 5, "heading_deg": 180}], "obstacles": [],
        "blocked": [i == nx * ny - 1 for i in range(nx * ny)],
        "wind": [[0.0, 0.0] if i % 2 else [0.3, 0.0] for i in range(nx * ny)],
        "terrain": {"x": {"lo": 0, "hi": 40, "n": 3}, "y": {"lo": 0, "hi": 40, "n": 3},
                    "z": [2.0] * 9},
        "displacement": {"actions": [0, -1, 1], "dxy": [[10.0, 0.0] * 3 for _ in range(n)]},
    }


def test_phases_decisions_and_answers():
    s = GcsState()
    feed = Feeder(s)
    feed(VEHICLE, heartbeat())
    feed(DAEMON, daemon_hb())
    assert s.mode == "LOITER" and s.armed is False and s.daemon_up()
    s.command_sent("start")
    assert feed(DAEMON, mavlink.MAVLink_command_ack_message(300, 0, 0, 0, 255, 190)) == ["ack"]
    assert s.last_ack["verb"] == "start" and s.last_ack["result"] == "ACCEPTED"
    # The vehicle's own ack of a command the daemon forwarded is not the daemon's answer.
    s.command_sent("hold")
    assert feed(VEHICLE, mavlink.MAVLink_command_ack_message(193, 4, 0, 0, 255, 190)) == []
    assert "phase" in feed(DAEMON, text("flying"))
    assert s.phase == "flying" and s.flying
    feed(VEHICLE, heartbeat(armed=True, mode=2))
    assert s.mode == "VELOCITY" and s.armed
    ev = decision(feed, 20000, -1, [3, 1, 0, 0], df=(0.1, -0.2), value=0.25)
    assert ev.count("decision") == 1
    assert status.event_lines(s, ["decision"], prefix="") == [
        "decision #1 t=20.0 s action -1 value 0.2500 cell [3, 1, 0, 0] df (0.10, -0.20)"]
    d = s.decisions[-1]
    assert d.action == -1 and d.cell == [3, 1, 0, 0] and abs(d.df[1] + 0.2) < 1e-6
    assert abs(d.get("lw_value") - 0.25) < 1e-6 and abs(d.time_s - 20.0) < 1e-9
    ev = feed(DAEMON, text("hold: ground station abort", mavlink.MAV_SEVERITY_WARNING))
    assert s.phase == "hold" and s.ended and s.ending == "hold: ground station abort"
    assert status.event_lines(s, ev) == ["leeway: phase hold (hold: ground station abort)"]
    # A resume reopens the flight.
    feed(DAEMON, text("flying"))
    assert s.phase == "flying" and not s.ended
    feed(DAEMON, text("failsafe: telemetry lost, holding", mavlink.MAV_SEVERITY_CRITICAL))
    assert s.phase == "failsafe"
    # A pilot's takeover ends the flight too, as its own phase.
    feed(DAEMON, text("engaging: waiting for armed and guided"))
    assert s.phase == "engaging"
    feed(DAEMON, text("flying"))
    assert s.flying and not s.ended
    feed(DAEMON, text("pilot override: mode changed to 3", mavlink.MAV_SEVERITY_WARNING))
    assert s.phase == "override" and s.ended and s.ending == "pilot override: mode changed to 3"


def test_unknown_values_and_texts_are_shown():
    s = GcsState()
    feed = Feeder(s)
    feed(DAEMON, daemon_hb())
    feed(DAEMON, nvf(5000, "lw_later", 3.0))
    feed(DAEMON, text("leeway: pilot took over"))
    assert s.values["lw_later"][0] == 3.0
    assert s.phase is None  # an unknown text names no phase
    shown = "\n".join(status.lines(s))
    assert "lw_later 3" in shown and "pilot took over" in shown
    assert status.event_lines(s, ["value_changed"]) == ["leeway: lw_later = 3"]
    # A NAMED_VALUE_FLOAT from someone else is not the daemon's.
    feed(VEHICLE, nvf(5000, "lw_action", 1.0))
    assert not s.decisions and "lw_action" not in s.values


def test_the_terrain_guard_is_shown_and_its_hold_ends_the_flight():
    s = GcsState()
    feed = Feeder(s)
    feed(DAEMON, daemon_hb())
    feed(DAEMON, text("flying"))
    assert s.guard is None and "terrain" not in "\n".join(status.lines(s))
    ev = feed(DAEMON, text("terrain guard: 2.1 m above ground, climbing", mavlink.MAV_SEVERITY_WARNING))
    assert "guard" in ev and s.guard == "climbing"
    assert s.phase == "flying", "the guard's warning is no phase"
    assert "terrain      climbing  (terrain guard: 2.1 m above ground, climbing)" in status.lines(s)
    assert status.event_lines(s, ["guard"]) == [
        "leeway: terrain guard climbing (terrain guard: 2.1 m above ground, climbing)"]
    # The once-a-second value agrees: no new event; a change is one.
    assert "guard" not in feed(DAEMON, nvf(6000, "lw_guard", 1.0))
    assert "guard" in feed(DAEMON, nvf(7000, "lw_guard", 0.0)) and s.guard == "clear"
    feed(DAEMON, text("terrain guard: 4.2 m above ground, resumed"))
    assert s.guard == "clear"
    # The hard floor: a hold of its own reason, the end of the flight.
    ev = feed(DAEMON, text("hold: terrain 1.9 m above ground", mavlink.MAV_SEVERITY_WARNING))
    assert "phase" in ev and s.phase == "hold"
    assert s.ended and s.ending == "hold: terrain 1.9 m above ground" and not s.crashed
    # From the vehicle, such a text is not the daemon's guard.
    s2 = GcsState()
    Feeder(s2)(VEHICLE, text("terrain guard: 1.0 m above ground, climbing"))
    assert s2.guard is None


def test_track_and_summary_follow_leeway_demo():
    m = small_map()
    s = GcsState(m)
    feed = Feeder(s)
    feed(VEHICLE, heartbeat())
    feed(DAEMON, daemon_hb())
    # Before the flight starts, positions are not the track.
    feed(VEHICLE, position(1000, 35.0, 5.0))
    assert s.track == [] and abs(s.agl() - 3.0) < 1e-9
    feed(DAEMON, text("flying"))
    feed(VEHICLE, position(2000, 35.0, 5.0))
    decision(feed, 2000, 0, [3, 0, 1, 0], df=(-0.5, 0.0))
    d = s.decisions[-1]
    # Predicted: the measured point + 10 m north (the table) + df T = -10 m: no move.
    assert d.predicted == ((35.0, 5.0), (3, 0))
    feed(VEHICLE, position(12000, 25.0, 5.0, z=-4.5))
    feed(VEHICLE, position(22000, 15.0, 5.0))
    assert s.next_decision_in_s() == 0.0
    feed(VEHICLE, position(32000, 5.0, 5.0))  # the goal cell: the track ends here
    feed(VEHICLE, position(42000, 5.0, 15.0))
    feed(DAEMON, text("goal reached", mavlink.MAV_SEVERITY_NOTICE))
    assert s.phase == "goal" and s.reached
    f = s.flight_summary()
    assert f["track_points"] == 4 and abs(f["distance_m"] - 30.0) < 1e-9
    assert abs(f["flight_time_s"] - 30.0) < 1e-9 and f["decisions"] == 1
    assert abs(f["min_agl_m"] - 2.5) < 1e-9 and abs(f["closest_m"]) < 1e-9
    assert summary.text(s) == (
        "result       REACHED the destination\n"
        "ending       goal reached\n"
        "flight time  30 s (vehicle time)\n"
        "closest      0.0 m from the destination\n"
        "min height   2.50 m above ground\n"
        "flown        30 m over ground, 1 decisions\n"
    )


def test_the_daemons_predicted_cell_wins_over_the_maps_reckoning():
    m = small_map()
    s = GcsState(m)
    feed = Feeder(s)
    feed(DAEMON, text("flying"))
    feed(VEHICLE, position(2000, 35.0, 5.0))
    # The map reckons (35, 5) + 10 m north - 10 m (df T) = (35, 5), cell (3, 0); the daemon,
    # integrating from the measured point, predicted cell (2, 0): its cell is drawn.
    decision(feed, 2000, 0, [3, 0, 1, 0], df=(-0.5, 0.0), predicted=[0, 2, 0, 1, 0])
    d = s.decisions[-1]
    assert d.daemon_predicted == (2, 0)
    assert d.predicted == ((25.0, 5.0), (2, 0))
    # The goal, by the daemon: the goal cell's centre.
    decision(feed, 22000, 0, [3, 0, 1, 0], df=(-0.5, 0.0), predicted=[1, -1, -1, -1, -1])
    assert s.decisions[-1].predicted == ((5.0, 5.0), "goal")
    # Out of the area: the map's own point, the daemon's class.
    decision(feed, 42000, 0, [3, 0, 1, 0], df=(0.0, 0.0), predicted=[2, -1, -1, -1, -1])
    assert s.decisions[-1].predicted == ((45.0, 5.0), "out")
    # Without map data the status line still names the daemon's prediction.
    bare = GcsState()
    feed = Feeder(bare)
    feed(DAEMON, text("flying"))
    decision(feed, 2000, 1, [3, 0, 1, 0], predicted=[3, -1, -1, -1, -1])
    assert bare.decisions[-1].predicted is None
    assert any("predicted obstacle" in line for line in status.lines(bare))


def test_a_crash_ends_the_flight_from_the_heartbeat():
    s = GcsState(small_map())
    feed = Feeder(s)
    feed(VEHICLE, heartbeat(armed=True))
    feed(DAEMON, text("flying"))
    feed(VEHICLE, position(1000, 35.0, 5.0))
    feed(VEHICLE, heartbeat(armed=True, status=mavlink.MAV_STATE_EMERGENCY))
    feed(VEHICLE, position(2000, 30.0, 5.0))
    f = s.flight_summary()
    assert s.crashed and f["ending"] == "vehicle emergency (crashed)" and f["track_points"] == 1
    assert summary.text(s).startswith("result       did NOT reach the destination\n")


def test_map_document_errors_name_the_problem(tmp_path):
    p = tmp_path / "m.json"
    for text, said in [('{"format": "other", "version": 1}', "format 'other'"),
                       ("{nope", "is not JSON"),
                       ('{"format": "leeway-map", "version": 1}', "missing or bad field")]:
        p.write_text(text)
        try:
            mapdata.load(str(p))
            raise AssertionError("accepted %r" % text)
        except mapdata.MapDataError as e:
            assert said in str(e), (text, str(e))
