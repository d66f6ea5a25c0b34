#!/usr/bin/env python3
"""MAVProxy against `leeway fly`, typed on its standard input as a person types: the
parameters of component 191 reachable with MAVProxy's default settings, `wp clear` and `long`
of an unknown command id answered.

Run with MAVLINK20=1, in the venv tests/pyenv.sh builds (MAVProxy 1.8.75). Every wait is
bounded. Prints one JSON object on stdout; exit status 0 when every check passed, 1 with the
failed check named otherwise.

  gcs_mavproxy.py --port PORT [--timeout S]

Two MAVProxy runs (modules param, ftp, wp, cmdlong; `--nowait --no-state`):
1. defaults (target component 0, which MAVProxy's parameter module reads as the autopilot,
   1): its own parameter load from the vehicle makes the daemon push its parameters, so
   `param fetch LW_SP_HZ` (to the autopilot: the flight controller's, nothing from 191),
   then `set target_component 191` and `param set LW_TLM_TMO 3` find the parameter, and
   `param show` has the daemon's echo;
2. `--cmd "set target_system 1" --cmd "set target_component 191"` from the start: MAVProxy's first parameter load is
   MAVFTP to 191, NAKed at once, then PARAM_REQUEST_LIST: "Received 8 parameters" (the
   seconds it took are reported); `param fetch LW_SP_HZ`; `wp clear` (the daemon's refusal,
   its chunks shown as one line); `long 31337` (COMMAND_ACK UNSUPPORTED, result 3).
"""
import argparse
import json
import os
import re
import subprocess
import sys
import time

from conftest import Lines, stop_child  # noqa: E402  (the tests' child helpers)

if os.environ.get("MAVLINK20") != "1":
    print(json.dumps({"ok": False, "failed": "MAVLINK20=1 is not set"}))
    sys.exit(1)


class CheckFailed(Exception):
    pass


def check(cond, what):
    if not cond:
        raise CheckFailed(what)


def bare(line):
    return re.sub(r"^(\S+> )+", "", line)


class MAVProxy:
    """One mavproxy.py process: commands in on stdin, its output lines read by a thread."""

    def __init__(self, port, cmds=()):
        exe = os.path.join(os.path.dirname(sys.executable), "mavproxy.py")
        argv = [sys.executable, exe, "--master", "udpout:127.0.0.1:%d" % port, "--nowait",
                "--no-state", "--default-modules", "param,ftp,wp,cmdlong"]
        for c in cmds:
            argv += ["--cmd", c]
        self.p = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True,
                                  env=dict(os.environ, MAVLINK20="1"))
        self.out = Lines(self.p.stdout)

    def say(self, cmd):
        self.p.stdin.write(cmd + "\n")
        self.p.stdin.flush()

    def until(self, cond, timeout):
        """The first new line satisfying cond within timeout s, else None; the line without
        the prompts MAVProxy writes before its output ("MAV> ", "LOITER> ")."""
        line = self.out.until(lambda l: cond(bare(l)), timeout)
        return None if line is None else bare(line)

    def stop(self):
        stop_child(self.p, timeout=5)


def defaults(port, t, out):
    mp = MAVProxy(port)
    try:
        check(mp.until(lambda l: "online system 1" in l, t), "MAVProxy sees the vehicle")
        mp.say("param fetch LW_SP_HZ")
        check(mp.until(lambda l: "Requested parameter LW_SP_HZ" in l, t), "param fetch sent")
        # Addressed to the autopilot: the flight controller's to answer (it has no LW_SP_HZ).
        answered = mp.until(lambda l: l.startswith("LW_SP_HZ = "), 3)
        check(answered is None, "no answer from 191 to a read addressed to the autopilot")
        mp.say("set target_component 191")
        mp.say("param set LW_TLM_TMO 3")
        mp.say("param show LW_TLM_TMO")
        shown = mp.until(lambda l: l.startswith("LW_TLM_TMO") or "Unable to find" in l, t)
        check(shown is not None and "Unable to find" not in shown,
              "param set finds the pushed parameter: %s" % shown)
        # The set's echo updates MAVProxy's copy.
        for _ in range(20):
            mp.say("param show LW_TLM_TMO")
            shown = mp.until(lambda l: l.startswith("LW_TLM_TMO"), t)
            if shown is not None and shown.split()[-1].startswith("3.0"):
                break
            time.sleep(0.5)
        check(shown is not None and shown.split()[-1].startswith("3.0"),
              "LW_TLM_TMO set to 3: %s" % shown)
        out["defaults"] = "param set LW_TLM_TMO 3 after the push"
    finally:
        mp.stop()


def at_191(port, t, out):
    # With target_system still 0 (before the vehicle's heartbeat) MAVProxy 1.8.75's MAVFTP
    # worker never took the daemon's NAK in our runs; a person sets both.
    mp = MAVProxy(port, ["set target_system 1", "set target_component 191"])
    try:
        t0 = time.monotonic()
        got = mp.until(lambda l: "Received 8 parameters" in l, t)
        check(got is not None, "MAVProxy's load of 191: MAVFTP NAKed, then the list")
        out["fetch_all_s"] = round(time.monotonic() - t0, 2)
        mp.say("param fetch LW_SP_HZ")
        check(mp.until(lambda l: l.startswith("LW_SP_HZ = "), t), "param fetch LW_SP_HZ answered")
        mp.say("wp clear")
        line = mp.until(lambda l: "mission clear refused" in l, t)
        check(line is not None and "DO_PAUSE_CONTINUE 0" in line,
              "wp clear refused, the reason on one line: %s" % line)
        mp.say("long 31337")
        ack = mp.until(lambda l: "COMMAND_ACK" in l and "31337" in l, t)
        check(ack is not None and "result : 3" in ack, "long 31337 answered UNSUPPORTED: %s" % ack)
    finally:
        mp.stop()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--timeout", type=float, default=30.0)
    args = ap.parse_args()
    out = {"ok": False}
    try:
        defaults(args.port, args.timeout, out)
        at_191(args.port, args.timeout, out)
        out["ok"] = True
    except CheckFailed as e:
        out["failed"] = str(e)
    print(json.dumps(out))
    sys.exit(0 if out["ok"] else 1)


if __name__ == "__main__":
    main()
