"""The committed flight (tests/gcs/data, made by make_data.py with leeway-sitl, leeway fly
and leeway-gcs --tlog): its replay reproduces the decisions the daemon logged, its summary
is the live view's, and a paced replay takes the recorded time over the speed."""
import json
import os
import subprocess
import time

from conftest import DATA, gcs_cmd

TLOG = os.path.join(DATA, "flight-I.tlog")


def run_gcs(args, timeout=120):
    return subprocess.run([gcs_cmd()] + [str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout)


def test_replay_reproduces_the_recorded_decisions(recorded_map_json):
    want = json.load(open(os.path.join(DATA, "flight-I.decisions.json")))
    r = run_gcs(["replay", TLOG, "--speed", 0, "--json", "--map-data", recorded_map_json])
    assert r.returncode == 0, r.stderr
    lines = [json.loads(line) for line in r.stdout.splitlines()]
    got = [s["decision"] for s in lines if "decision" in s["events"]]
    assert len(got) == len(want) == 16
    agree = 0
    for g, w in zip(got, want):
        v = g["values"]
        assert abs(g["time_s"] - w["t"]) < 0.051, (g, w)
        assert v["lw_action"] == w["action"], (g, w)
        assert abs(v["lw_value"] - w["score"]) < 6e-5, (g, w)
        assert abs(v["lw_df_x"] - w["df"][0]) < 0.006 and abs(v["lw_df_y"] - w["df"][1]) < 0.006
        # The predicted end cell shown is the daemon's s'_e (x-y part), as its log says: it is
        # published with the decision (lw_pcls, lw_pix, lw_piy), not reckoned by the map.
        cls = g["predicted"]["cell"]
        daemon = w["predicted"]
        if isinstance(cls, list):
            agree += daemon.startswith("cell [%d, %d," % (cls[0], cls[1]))
        else:
            agree += daemon == cls
    assert agree == len(want), agree
    final = lines[-1]
    assert final["phase"] == "goal" and final["flight"]["reached"]


def test_summary_of_the_recorded_flight_is_the_live_one(recorded_map_json):
    r = run_gcs(["summary", TLOG, "--map-data", recorded_map_json])
    assert r.returncode == 0, r.stderr
    assert r.stdout == open(os.path.join(DATA, "flight-I.summary.txt")).read()


def test_a_paced_replay_takes_the_recorded_time_over_the_speed(tmp_path):
    # The first 20 s of the recording, cut at a frame boundary (8-byte stamp + frame).
    from leeway_gcs import tlog

    cut = tmp_path / "cut.tlog"
    with open(TLOG, "rb") as src, open(cut, "wb") as out:
        first = None
        for ts, m in tlog.messages(TLOG):
            first = ts if first is None else first
            if ts - first > 20.0:
                break
            out.write(src.read(8 + len(m.get_msgbuf())))
    stamps = [ts for ts, _ in tlog.messages(str(cut))]
    span = stamps[-1] - stamps[0]
    assert span > 15.0
    t0 = time.monotonic()
    r = run_gcs(["replay", cut, "--speed", 10, "--once"])
    took = time.monotonic() - t0
    assert r.returncode == 0, r.stderr
    assert took >= span / 10 * 0.95, (took, span)
    assert "phase        flying" in r.stdout, r.stdout


def test_a_missing_or_empty_tlog_is_an_error(tmp_path):
    r = run_gcs(["replay", tmp_path / "nope.tlog", "--speed", 0])
    assert r.returncode == 2 and "no tlog at" in r.stderr
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    r = run_gcs(["replay", empty, "--speed", 0, "--json"])
    assert r.returncode == 1 and "holds no messages" in r.stderr


def test_without_a_terminal_the_view_logs_its_events():
    r = run_gcs(["replay", TLOG, "--speed", 0])
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert sum(line.startswith("decision #") for line in lines) == 16
    assert "phase flying (flying)" in lines and lines.count("phase goal (goal reached)") == 1
    assert "[daemon] goal reached" in lines


def test_a_map_window_without_a_display_or_a_map_says_why(map_json):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([gcs_cmd(), "replay", TLOG, "--speed", "0", "--map-window",
                        "--map-data", map_json], capture_output=True, text=True, timeout=120,
                       env=env)
    assert r.returncode == 2 and "needs a display" in r.stderr and "--png-every" in r.stderr, r
    r = subprocess.run([gcs_cmd(), "replay", TLOG, "--speed", "0", "--map-window"],
                       capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 2 and "--map-window needs the mission's map" in r.stderr, r
