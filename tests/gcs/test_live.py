"""leeway-gcs against the real thing: `leeway-sitl` and `leeway fly` children on 127.0.0.1
(ports from port 0), the tool as its console script. A flight to the goal watched by the
status view (headless) with the live map and a tlog; commands signed and unsigned; the
replay of that tlog against the daemon's own decision log; MAVProxy with `module load leeway`.
"""
import hashlib
import json
import os
import subprocess
import sys

from conftest import Lines, daemon_decisions, gcs_cmd, stop_child
from pngcheck import track_pixels


def run_gcs(args, timeout):
    return subprocess.run([gcs_cmd()] + [str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout)


def states(stdout):
    return [json.loads(line) for line in stdout.splitlines() if line.startswith("{")]


def test_the_status_view_follows_a_flight_to_the_goal(flights, map_json, tmp_path):
    daemon_tlog = tmp_path / "daemon.tlog"
    f = flights(tlog=str(daemon_tlog))
    tlog = tmp_path / "gcs.tlog"
    png = tmp_path / "png"
    r = run_gcs(["--connect", f.connect, "--map-data", map_json, "--json",
                 "--do", "start,phase=goal", "--timeout", 200, "--tlog", tlog,
                 "--png-every", 4, "--png-dir", png], timeout=260)
    log = f.stop()
    assert r.returncode == 0, r.stderr
    seen = states(r.stdout)
    final = seen[-1]
    # The view followed the daemon: its answer, engaging (arm and guided asked for once), flying,
    # then the goal.
    assert seen[0]["last_ack"] is None or seen[0]["last_ack"]["verb"] == "start"
    acks = [s["last_ack"] for s in seen if "ack" in s["events"]]
    assert acks and acks[-1]["result"] == "ACCEPTED", acks
    phases = [s["phase"] for s in seen if "phase" in s["events"]]
    # Before the start the daemon's lw_phase says it waits (when one came before the answer).
    if phases[0] == "idle":
        first = next(s for s in seen if "phase" in s["events"])
        assert first["phase_text"] == "waiting for start (lw_phase 0)", first
        phases = phases[1:]
    assert phases[:2] == ["engaging", "flying"] and phases[-1] == "goal", phases
    assert final["phase_text"] == "goal reached"
    assert final["vehicle"]["mode"] == "LOITER" or final["vehicle"]["armed"] is not None
    assert final["vehicle"]["wind"] is not None and final["vehicle"]["agl_m"] is not None
    assert final["rates"]["LOCAL_POSITION_NED"] > 1.0
    flight = final["flight"]
    assert flight["reached"] and not flight["crashed"]
    # Every decision the daemon logged, and only those, reached the view.
    daemon = daemon_decisions(log)
    assert len(daemon) >= 5
    assert final["decisions"] == flight["decisions"] == len(daemon)
    stop = [line for line in log if "leeway fly: stopped" in line]
    assert stop and ("%d decisions" % len(daemon)) in stop[0], stop
    # The flight as `leeway demo` reports it: the paper mission from I reaches in about
    # 300 s, 4.9 m above ground at the lowest (README).
    assert 200 < flight["flight_time_s"] < 500 and 3.0 < flight["min_agl_m"] < 7.0, flight
    assert flight["closest_m"] < 10.0
    # Map frames: every 4th decision, and a final one with the whole track.
    frames = sorted(p.name for p in png.iterdir())
    assert "map-0004.png" in frames and "map-final.png" in frames, frames
    first, last = track_pixels(png / "map-0004.png"), track_pixels(png / "map-final.png")
    assert last > first + 1000, (first, last)

    # The recording replays to the same decisions, as the daemon logged them.
    r = run_gcs(["replay", tlog, "--speed", 0, "--json", "--map-data", map_json], timeout=120)
    assert r.returncode == 0, r.stderr
    replayed = [s["decision"] for s in states(r.stdout) if "decision" in s["events"]]
    assert len(replayed) == len(daemon)
    for got, want in zip(replayed, daemon):
        v = got["values"]
        assert abs(got["time_s"] - want["t"]) < 0.051
        assert v["lw_action"] == want["action"]
        assert abs(v["lw_value"] - want["score"]) < 6e-5
        assert abs(v["lw_df_x"] - want["df"][0]) < 0.006 and abs(v["lw_df_y"] - want["df"][1]) < 0.006
    # The daemon's own tlog (its flight-controller link, and what it published itself)
    # replays to the same flight: the track, the vehicle and every decision; its summary says
    # what happened.
    r = run_gcs(["replay", daemon_tlog, "--speed", 0, "--json", "--map-data", map_json], timeout=120)
    assert r.returncode == 0, r.stderr
    fc_side = states(r.stdout)[-1]
    assert fc_side["decisions"] == len(daemon) and fc_side["flight"]["track_points"] > 1000, fc_side["flight"]
    assert fc_side["vehicle"]["mode"] == "LOITER" and fc_side["phase"] == "goal"
    r = run_gcs(["summary", daemon_tlog, "--map-data", map_json], timeout=120)
    assert r.returncode == 0, r.stderr
    own = r.stdout.splitlines()
    assert own[0] == "result       REACHED the destination", own
    assert own[5].endswith("%d decisions" % len(daemon)), own
    # And the summary is the live view's.
    r = run_gcs(["summary", tlog, "--map-data", map_json], timeout=120)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "result       REACHED the destination"
    assert lines[1] == "ending       goal reached"
    assert lines[5] == "flown        %.0f m over ground, %d decisions" % (flight["distance_m"], len(daemon))


def test_commands_round_trip_signed_and_an_unsigned_one_gets_no_answer(flights, tmp_path):
    key = tmp_path / "key.hex"
    key.write_text("5a" * 32 + "\n")
    key.chmod(0o600)  # a key others may read is refused
    f = flights(key_file=str(key))
    # The status text, once, before the start.
    r = run_gcs(["--connect", f.connect, "--signing-key", key, "--once", "--timeout", 30], timeout=60)
    assert r.returncode == 0, r.stderr
    assert "daemon UP" in r.stdout and "vehicle      mode LOITER" in r.stdout, r.stdout
    # Unsigned: the daemon accepts nothing from us, not even our heartbeat, so it never
    # talks to us; the tool says why it gave up.
    r = run_gcs(["--connect", f.connect, "--json", "--do", "start", "--timeout", 6], timeout=60)
    assert r.returncode == 1 and "--signing-key" in r.stderr, r.stderr
    assert json.loads(r.stdout.splitlines()[-1])["last_ack"] is None
    # Signed: start, hold, resume, each answered.
    r = run_gcs(["--connect", f.connect, "--signing-key", key, "--json", "--timeout", 150,
                 "--do", "start,decisions=2,hold,phase=hold,resume,phase=flying"], timeout=200)
    log = f.stop()
    assert r.returncode == 0, r.stderr
    seen = states(r.stdout)
    acks = [(s["last_ack"]["verb"], s["last_ack"]["result"]) for s in seen if "ack" in s["events"]]
    assert ("start", "ACCEPTED") in acks and ("hold", "ACCEPTED") in acks
    assert acks[-1] == ("resume", "ACCEPTED"), acks
    phases = [(s["phase"], s["phase_text"]) for s in seen if "phase" in s["events"]]
    if phases[0] == ("idle", "waiting for start (lw_phase 0)"):
        phases = phases[1:]
    engaging = ("engaging", "engaging: waiting for armed and guided")
    assert phases == [engaging, ("flying", "flying"), ("hold", "hold: ground station abort"),
                      engaging, ("flying", "flying")], phases
    cmds = [json.loads(line)["fields"].get("cmd") for line in log if "ground-station command" in line]
    assert cmds == ["Start", "Hold", "Resume"], cmds


def test_mavproxy_loads_the_module_and_it_answers_its_commands(flights, tmp_path):
    # A signed link: MAVProxy's `signing setup PASSPHRASE` key is the passphrase's SHA-256
    # (one word: MAVProxy takes the first).
    key = tmp_path / "key.hex"
    key.write_text(hashlib.sha256(b"leeway-over-the-hills").hexdigest() + "\n")
    key.chmod(0o600)  # a key others may read is refused
    f = flights(key_file=str(key))
    mavproxy = os.path.join(os.path.dirname(sys.executable), "mavproxy.py")
    p = subprocess.Popen(
        [sys.executable, mavproxy, "--master", f.connect, "--nowait", "--default-modules",
         "cmdlong,signing", "--logfile", str(tmp_path / "mav.tlog")],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        cwd=str(tmp_path), env=dict(os.environ, MAVLINK20="1"),
    )
    out = Lines(p.stdout)

    def say(cmd):
        p.stdin.write(cmd + "\n")
        p.stdin.flush()

    try:
        # Commands go in on MAVProxy's standard input, as a person types them.
        say("signing setup leeway-over-the-hills")
        say("module load leeway")
        assert out.until(lambda l: "leeway: loaded" in l, 60), out.all
        say("leeway start")
        assert out.until(lambda l: "leeway: start: ACCEPTED" in l, 60), out.all
        assert out.until(lambda l: "leeway: decision #2" in l, 120), out.all
        say("leeway hold")
        assert out.until(lambda l: "leeway: hold: ACCEPTED" in l, 30), out.all
        assert out.until(lambda l: "leeway: phase hold" in l, 30), out.all
        say("leeway resume")
        assert out.until(lambda l: "leeway: resume: ACCEPTED" in l, 30), out.all
        # (The daemon answers first, then says its new phase.)
        assert out.until(lambda l: "leeway: phase flying" in l, 30), out.all
        say("leeway status")
        assert out.until(lambda l: "phase        flying" in l, 30), out.all[-30:]
    finally:
        stop_child(p)
    # MAVProxy's own tlog replays in leeway-gcs, decisions and all (MAVProxy writes it from a
    # queue and a stopped MAVProxy loses the last seconds, so only the start is sure).
    r = run_gcs(["replay", tmp_path / "mav.tlog", "--speed", 0, "--json"], timeout=120)
    assert r.returncode == 0, r.stderr
    final = states(r.stdout)[-1]
    assert final["decisions"] >= 1 and "flying" in final["texts"], final
