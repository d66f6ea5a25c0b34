"""The status view on a real terminal (a pseudo-terminal): it draws in place, follows a
replay, and quits on q."""
import os
import select
import subprocess
import time

from conftest import DATA, gcs_cmd


def on_a_terminal(args, wait_for, timeout=60):
    """Run leeway-gcs on a pty until its screen shows `wait_for`, then press q; the screen
    text seen and the exit status."""
    master, slave = os.openpty()
    p = subprocess.Popen([gcs_cmd()] + args, stdin=slave, stdout=slave, stderr=slave,
                         env=dict(os.environ, TERM="xterm", LINES="40", COLUMNS="160"),
                         close_fds=True)
    os.close(slave)
    seen = b""
    end = time.monotonic() + timeout
    try:
        while time.monotonic() < end and wait_for.encode() not in seen:
            r, _, _ = select.select([master], [], [], 0.2)
            if r:
                try:
                    seen += os.read(master, 65536)
                except OSError:
                    break
        os.write(master, b"q")
        code = p.wait(timeout=20)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=10)
        os.close(master)
    return seen.decode("utf-8", "replace"), code


def test_the_live_view_draws_and_quits_on_q():
    # Nobody at that address: the view says it is waiting, and q still quits.
    screen, code = on_a_terminal(["--connect", "udpout:127.0.0.1:9"], "keys: s start")
    assert "link waiting" in screen and "keys: s start" in screen, screen
    assert code == 0


def test_the_replay_view_follows_the_recorded_flight():
    screen, code = on_a_terminal(["replay", os.path.join(DATA, "flight-I.tlog"), "--speed", "0"],
                                 "goal reached")
    # (curses redraws only what changed, so look for the words, not whole lines.)
    assert "goal reached" in screen and "decision" in screen, screen[-2000:]
    assert code == 0
