"""`leeway-eval-ray` on a local Ray cluster of two worker processes, against the one-machine
`leeway eval` of the same command, byte for byte; one Ray worker is killed mid-campaign (its
shard reruns). Runs target/debug/leeway and leeway-sitl (scripts/test.sh builds them first).

Bounded: a 7000-state copy of the paper mission, 8 flights of at most 40 s of vehicle time,
4 shards; every process has a time limit, and the cluster (started here, in its own process
group, on 127.0.0.1) is ended by its process group, never by `ray stop` (which ends every Ray
on the machine).
"""

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LEEWAY = os.path.join(REPO, "target", "debug", "leeway")
BIN = os.path.dirname(sys.executable)
COMPARED = ["table.md", "table.csv", "flights.csv", "flights.jsonl", "command.txt",
            "tracks-I-paper.png", "policies/uniform_0.4_0.policy"]


def small_mission(path):
    """The paper mission on a coarser grid: the same terrain, a tenth of the states."""
    with open(os.path.join(REPO, "mission", "paper-hills.toml")) as f:
        text = f.read()
    for old, new in [
        ("x = { lo = -100.0, hi = 100.0, n = 20 }", "x = { lo = -100.0, hi = 100.0, n = 10 }"),
        ("y = { lo = -100.0, hi = 100.0, n = 20 }", "y = { lo = -100.0, hi = 100.0, n = 10 }"),
        ("psi = { lo = 90.0, hi = 270.0, n = 20 }", "psi = { lo = 90.0, hi = 270.0, n = 10 }"),
    ]:
        assert old in text, old
        text = text.replace(old, new)
    with open(path, "w") as f:
        f.write(text)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def shard_workers():
    """(pid, parent pid) of every running `leeway eval ... --shard` of this test's binary."""
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                argv = f.read().split(b"\0")
            with open(f"/proc/{pid}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if argv and argv[0] == LEEWAY.encode() and b"--shard" in argv:
            found.append((int(pid), ppid))
    return found


@pytest.fixture
def cluster():
    """A head node with 2 CPUs (two worker processes for 1-CPU tasks) on 127.0.0.1."""
    port = free_port()
    temp = tempfile.mkdtemp(prefix="lwray")  # short: Ray's socket paths have a length limit
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    head = subprocess.Popen(
        [os.path.join(BIN, "ray"), "start", "--head", "--block", "--node-ip-address=127.0.0.1",
         f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
         "--disable-usage-stats", f"--temp-dir={temp}"],
        env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        yield f"127.0.0.1:{port}"
    finally:
        for sig, wait in ((signal.SIGTERM, 10), (signal.SIGKILL, 5)):
            try:
                os.killpg(head.pid, sig)
            except ProcessLookupError:
                break
            try:
                head.wait(timeout=wait)
                break
            except subprocess.TimeoutExpired:
                continue
        try:
            os.killpg(head.pid, signal.SIGKILL)  # whatever of the group outlived its leader
        except ProcessLookupError:
            pass
        shutil.rmtree(temp, ignore_errors=True)


def test_a_ray_campaign_with_a_lost_worker_gives_the_one_machine_files(tmp_path, cluster):
    assert os.access(LEEWAY, os.X_OK), f"{LEEWAY}: build it (cargo build --workspace --bins)"
    small_mission(tmp_path / "small.toml")
    args = ["small.toml", "--starts", "I,II", "--winds", "uniform:0.4", "--truth", "analytic:0.4",
            "--rule", "paper,expected", "--seeds", "2", "--jitter", "2", "--max-time", "40",
            "--jobs", "1", "-o", "out"]
    one = subprocess.run([LEEWAY, "eval", *args], cwd=tmp_path, capture_output=True, timeout=300)
    assert one.returncode == 0, one.stderr.decode()[-2000:]
    os.rename(tmp_path / "out", tmp_path / "one")

    driver = subprocess.Popen(
        [os.path.join(BIN, "leeway-eval-ray"), "--address", cluster, "--shards", "4",
         "--leeway", LEEWAY, "--", *args],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        env=dict(os.environ, RAY_USAGE_STATS_ENABLED="0"),
    )
    killed = None
    deadline = time.monotonic() + 300
    while driver.poll() is None and time.monotonic() < deadline:
        if killed is None:
            running = shard_workers()
            if running:
                killed = running[0]
                os.kill(killed[1], signal.SIGKILL)  # the Ray worker running that shard
        time.sleep(0.05)
    if driver.poll() is None:
        driver.kill()
    out, err = driver.communicate(timeout=30)
    log = err.decode(errors="replace")
    assert driver.returncode == 0, log[-3000:]
    assert killed is not None, "no shard was seen running: nothing was killed"
    assert log.count(" done: ") == 4, log
    for name in COMPARED:
        with open(tmp_path / "one" / name, "rb") as a, open(tmp_path / "out" / name, "rb") as b:
            assert a.read() == b.read(), f"{name} differs from the one-machine run's"
    # The killed shard's lost attempt left nothing; each shard once.
    shards = sorted(os.listdir(tmp_path / "out.shards"))
    assert shards == [f"shard-{k:05d}-of-00004" for k in range(4)], shards
    with open(tmp_path / "out" / "flights.csv") as f:
        assert len(f.read().splitlines()) == 1 + 8
