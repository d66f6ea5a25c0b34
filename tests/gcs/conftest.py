"""Fixtures of the leeway-gcs tests: the built binaries (target/debug, or $LEEWAY_BIN and
$LEEWAY_SITL), the paper mission's policy and map document, and real flights: a
`leeway-sitl` child and a `leeway fly` child on 127.0.0.1 ports chosen by the OS (port 0;
the daemon names its bound ground port in its JSON start-up log line). Every wait is
bounded; every child is killed at the end of its test.

Also the ground station's receive loop the pymavlink scripts share (`Station`: heartbeats
while it waits, every message kept) and a MAVLink 1 ground station (`V1Link`)."""
import collections
import json
import os
import queue
import re
import socket
import subprocess
import sys
import threading
import time

import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
MISSION = os.path.join(REPO, "mission", "paper-hills.toml")
DATA = os.path.join(os.path.dirname(__file__), "data")
#: The SITL's speed-up: high enough for a short run (a flight to the goal in about 40 s),
#: low enough that a Python ground station parsing all the telemetry (70 messages per
#: vehicle second, about 0.2 ms each in pymavlink) keeps up on a loaded 2-core machine; at
#: 20x it fell behind with a load of 8 and the kernel dropped datagrams.
SPEEDUP = float(os.environ.get("LEEWAY_GCS_TEST_SPEEDUP", "8"))


def binary(env, name):
    p = os.environ.get(env) or os.path.join(REPO, "target", "debug", name)
    if not os.path.exists(p):
        pytest.fail("%s not built (%s): run `cargo build --workspace --bins` first" % (name, p))
    return p


@pytest.fixture(scope="session")
def leeway_bin():
    return binary("LEEWAY_BIN", "leeway")


@pytest.fixture(scope="session")
def sitl_bin():
    return binary("LEEWAY_SITL", "leeway-sitl")


def run(cmd, timeout=120, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)
    assert r.returncode == 0, "%s failed (%d): %s %s" % (cmd, r.returncode, r.stdout, r.stderr)
    return r


@pytest.fixture(scope="session")
def policy(leeway_bin, tmp_path_factory):
    out = str(tmp_path_factory.mktemp("policy") / "paper.policy")
    run([leeway_bin, "plan", MISSION, "-o", out], timeout=300)
    return out


@pytest.fixture(scope="session")
def map_json(leeway_bin, policy, tmp_path_factory):
    out = str(tmp_path_factory.mktemp("map") / "map.json")
    run([leeway_bin, "policy", "map", policy, "--mission", MISSION, "-o", out])
    return out


@pytest.fixture(scope="session")
def recorded_map_json(leeway_bin, tmp_path_factory):
    """The map of the mission the recording in data/ was flown with: the paper mission before
    it had a [site], so the recording's LOCAL_POSITION_NED is the mission's own frame (and it
    holds no EKF origin to place it on a sited map)."""
    d = tmp_path_factory.mktemp("recorded")
    text = open(MISSION).read()
    start = text.index("[site]")
    end = text.find("\n[", start + 1)
    unsited = d / "paper-hills.toml"
    unsited.write_text(text[:start] + (text[end + 1:] if end >= 0 else ""))
    policy = str(d / "paper.policy")
    run([leeway_bin, "plan", str(unsited), "-o", policy], timeout=300)
    out = str(d / "map.json")
    run([leeway_bin, "policy", "map", policy, "--mission", str(unsited), "-o", out])
    return out


def gcs_cmd():
    """The installed console script beside this python (the venv tests/pyenv.sh made)."""
    return os.path.join(os.path.dirname(sys.executable), "leeway-gcs")


class Lines:
    """A child's output lines, read by a thread (so a full pipe never blocks it)."""

    def __init__(self, stream):
        self.q = queue.Queue()
        self.all = []
        threading.Thread(target=self._pump, args=(stream,), daemon=True).start()

    def _pump(self, stream):
        for line in stream:
            self.q.put(line.rstrip("\n"))
        self.q.put(None)

    def until(self, cond, timeout):
        """The first new line satisfying cond within timeout s, else None."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.q.get(timeout=min(0.2, max(0.01, end - time.monotonic())))
            except queue.Empty:
                continue
            if line is None:
                return None
            self.all.append(line)
            if cond(line):
                return line
        return None

    def drain(self, timeout=2.0):
        self.until(lambda _: False, timeout)
        return self.all


class Flight:
    """A SITL child and a daemon child flying the paper mission from start I."""

    def __init__(self, leeway_bin, sitl_bin, policy, key_file=None, tlog=None, start="I"):
        self.children = []
        sitl = subprocess.Popen(
            [sitl_bin, "--mission", MISSION, "--start", start, "--wind", "analytic:0.4",
             "--listen", "udpin:127.0.0.1:0", "--speedup", str(SPEEDUP), "--max-time", "3000"],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
        )
        self.children.append(sitl)
        out = Lines(sitl.stdout)
        line = out.until(lambda l: l.startswith("leeway-sitl listening on "), 30)
        assert line, "the SITL did not say where it listens: %s" % out.all
        self.sitl_addr = line.split()[-1]
        cmd = [leeway_bin, "fly", "--mission", MISSION, "--policy", policy,
               "--fc", "udpout:" + self.sitl_addr, "--gcs", "udpin:127.0.0.1:0",
               "--log-format", "json"]
        if key_file:
            cmd += ["--signing-key", key_file]
        if tlog:
            cmd += ["--tlog", tlog]
        daemon = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self.children.append(daemon)
        self.daemon = daemon
        self.log = Lines(daemon.stderr)
        line = self.log.until(lambda l: "local_gcs" in l, 30)
        assert line, "no start-up line from leeway fly: %s" % self.log.all
        local = json.loads(line)["fields"]["local_gcs"]
        self.gcs_port = int(local.rsplit(":", 1)[1])
        self.connect = "udpout:127.0.0.1:%d" % self.gcs_port

    def stop(self):
        """SIGTERM the daemon (it prints its summary), then the SITL; the daemon's log lines."""
        if self.daemon.poll() is None:
            self.daemon.terminate()
        lines = self.log.drain(3.0)
        for c in self.children:
            stop_child(c)
        return lines


def stop_child(c, timeout=10):
    """SIGTERM a child we started, SIGKILL it if it is still there after `timeout` s."""
    if c.poll() is None:
        c.terminate()
    try:
        c.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        c.kill()
        c.wait(timeout=timeout)


#: MAVLink ids: the vehicle's autopilot and the daemon (MAV_COMP_ID_ONBOARD_COMPUTER).
VEHICLE = 1
COMPANION = 191


class Station:
    """A ground station's receive loop on a pymavlink connection (or a `V1Link`): a
    heartbeat (MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID) every 0.5 s while it waits, as
    QGroundControl and MAVProxy send them, and every message seen kept in `seen` (frames
    pymavlink could not decode, its BAD_DATA, in `bad`)."""

    def __init__(self, conn):
        self.conn = conn
        self.last_hb = 0.0
        self.seen = []
        self.bad = []

    def beat(self):
        self.conn.mav.heartbeat_send(6, 8, 0, 0, 4)
        self.last_hb = time.monotonic()

    def wait(self, pred, secs):
        """The first message satisfying pred within secs wall seconds; None after."""
        deadline = time.monotonic() + secs
        while time.monotonic() < deadline:
            if time.monotonic() - self.last_hb > 0.5:
                self.beat()
            m = self.conn.recv_match(blocking=True, timeout=0.2)
            if m is None:
                continue
            if m.get_type() == "BAD_DATA":
                self.bad.append(m)
                continue
            self.seen.append(m)
            if pred(m):
                return m
        return None

    def hello(self, secs, components=(VEHICLE, COMPANION)):
        """Heartbeats until those of `components` have all come; whether they did."""
        got = set()
        want = set(components)
        self.wait(lambda m: m.get_type() == "HEARTBEAT" and got.add(m.get_srcComponent())
                  or want <= got, secs)
        return want <= got

    def ours(self, mtype):
        """A predicate: a message of type mtype from the daemon."""
        return lambda m: m.get_type() == mtype and m.get_srcComponent() == COMPANION

    def ack_of(self, command, secs):
        return self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command
                         and m.get_srcComponent() == COMPANION, secs)


class V1Link:
    """A MAVLink 1 ground station on loopback UDP: pymavlink's MAVLink 1 codec (the
    `pymavlink.dialects.v10` module mavutil loads when MAVLINK20 is unset) on a socket of its
    own, whatever MAVLINK20 says for the other stations of the process. It sends MAVLink 1
    only and never switches (mavutil would switch to 2 if the first byte it heard were a
    MAVLink 2 frame's); what it reads keeps its bytes (`get_msgbuf()`), so a test can tell
    the version each frame came in. Enough of a pymavlink connection for `Station`."""

    def __init__(self, port, source):
        from pymavlink.dialects.v10 import ardupilotmega as v1
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(("127.0.0.1", port))
        self.mav = v1.MAVLink(self, srcSystem=source[0], srcComponent=source[1])
        self.mav.robust_parsing = True
        self.pending = collections.deque()

    def write(self, buf):
        self.sock.send(buf)

    def recv_match(self, blocking=True, timeout=0.2):
        if not self.pending:
            self.sock.settimeout(timeout)
            try:
                data = self.sock.recv(65536)
            except socket.timeout:
                return None
            self.pending.extend(self.mav.parse_buffer(data) or [])
        return self.pending.popleft() if self.pending else None


DECISION = re.compile(
    r"decision t=(?P<t>[-\d.]+)s at .*?: action (?P<a>[-+]?\d+) \(score (?P<score>[-\d.e]+)\), "
    r"df=\((?P<dfx>[-\d.]+), (?P<dfy>[-\d.]+)\), predicted (?P<pred>.*)$"
)


def daemon_decisions(lines):
    """The decisions the daemon logged (JSON log lines), as dicts."""
    out = []
    for line in lines:
        if not line.startswith("{"):
            continue
        try:
            msg = json.loads(line)["fields"]["message"]
        except (ValueError, KeyError):
            continue
        m = DECISION.search(msg)
        if m:
            out.append({"t": float(m["t"]), "action": int(m["a"]), "score": float(m["score"]),
                        "df": [float(m["dfx"]), float(m["dfy"])], "predicted": m["pred"]})
    return out


@pytest.fixture
def flights(leeway_bin, sitl_bin, policy):
    made = []

    def fly(**kw):
        f = Flight(leeway_bin, sitl_bin, policy, **kw)
        made.append(f)
        return f

    yield fly
    for f in made:
        f.stop()
