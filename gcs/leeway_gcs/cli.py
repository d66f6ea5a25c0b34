"""`leeway-gcs`: the ground station's command line.

  leeway-gcs --connect udpout:HOST:14551 [--signing-key F] [MAP] [--tlog OUT.tlog]
             [--json | --once] [--do STEPS] [--timeout S] [--png-every N --png-dir D]
  leeway-gcs replay FLIGHT.tlog [--speed X] [MAP] [--json | --once] [--png-every N --png-dir D]
  leeway-gcs summary FLIGHT.tlog MAP   (a ground station's tlog, or the daemon's own --tlog)

MAP is `--map-data F.json` (from `leeway policy map`) or `--mission M --policy P` (runs
`leeway policy map`, the binary from --leeway or $LEEWAY_BIN or PATH). On a terminal the
status view updates in place (keys s start, h hold, r resume, m save the map, q quit); with
`--json` it prints one JSON state line per event (phase, decision, answer, text) and a last
one at exit; with `--once` it prints the status text once and exits (live: once both the
vehicle and the daemon were heard, or at --timeout). `--do` runs steps in order, each a
command (start, hold, resume: sent, signed with a key, and retried until the daemon answers
ACCEPTED, at most 10 tries) or a condition to wait for (`phase=goal`, `phase=hold`,
`decisions=3`), then exits 0; a command never accepted or --timeout exits 1.

SIGTERM (or SIGINT) ends it as q does: the last map frame (map-final.png with --png-every)
and the last JSON line are written, exit status 143 (130). Piped into a reader that stops
early (`| head`), it stops quietly.

Exit status: 0 done, 1 a failed step, a timeout or a runtime error, 2 bad arguments or files.
"""
import argparse
import json
import os
import signal
import sys
import tempfile
import time

os.environ.setdefault("MAVLINK20", "1")

from . import mapdata as md  # noqa: E402
from . import schema as sch  # noqa: E402
from . import status, summary, tlog  # noqa: E402
from .link import SigningKeyError  # noqa: E402
from .state import GcsState  # noqa: E402

COMMAND_TRIES = 10
#: The events a `--json` line is written for.
JSON_EVENTS = ("phase", "decision", "ack", "text", "destination")
COMMAND_WAIT_S = 2.0


class Usage(Exception):
    """Bad arguments or input files (exit 2)."""


class Stopped(Exception):
    """SIGTERM or SIGINT: finish the views and exit 128 + the signal."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _stop(signum, _frame):
    raise Stopped(signum)


def add_map_args(p):
    p.add_argument("--map-data", help="map document from `leeway policy map` (JSON)")
    p.add_argument("--mission", help="mission file (with --policy: runs `leeway policy map`)")
    p.add_argument("--policy", help="policy file")
    p.add_argument("--leeway", help="the leeway binary (default $LEEWAY_BIN or leeway on PATH)")


def add_view_args(p):
    p.add_argument("--json", action="store_true", help="headless: one JSON state line per event")
    p.add_argument("--once", action="store_true", help="print the status text once and exit")
    p.add_argument("--png-every", type=int, default=0, metavar="N",
                   help="write the map every N decisions (and at exit) to --png-dir")
    p.add_argument("--png-dir", default="gcs-map", help="where --png-every writes (default gcs-map)")
    p.add_argument("--map-window", action="store_true", help="show the map in a window")


def load_map(args, workdir):
    if args.map_data:
        return md.load(args.map_data)
    if args.mission or args.policy:
        if not (args.mission and args.policy):
            raise Usage("--mission and --policy go together")
        out = os.path.join(workdir, "map.json")
        return md.export(args.mission, args.policy, out, leeway=args.leeway)
    return None


def parse_steps(text):
    steps = []
    for raw in (text or "").split(","):
        s = raw.strip()
        if not s:
            continue
        if s in sch.COMMANDS:
            steps.append(("command", s))
        elif s.startswith("phase="):
            steps.append(("phase", s[len("phase="):]))
        elif s.startswith("decisions="):
            try:
                steps.append(("decisions", int(s[len("decisions="):])))
            except ValueError:
                raise Usage("--do step %r: expected decisions=N with N a whole number" % s)
        else:
            raise Usage("--do step %r: expected start, hold, resume, phase=NAME or decisions=N" % s)
    return steps


class Views:
    """What reacts to the state's events: JSON lines, map frames, a map window."""

    def __init__(self, state, args, mapdata, out=sys.stdout):
        self.state, self.args, self.out = state, args, out
        self.map = None
        if mapdata is not None and (args.png_every > 0 or args.map_window):
            from .mapview import MapView

            self.map = MapView(mapdata, window=args.map_window)
        self.frames = 0
        self.finished = False
        #: Neither JSON nor a terminal nor --once: a plain log of the events.
        self.text_log = not (args.json or args.once or interactive(args))

    def on_events(self, events):
        if self.args.json and any(e in JSON_EVENTS for e in events):
            self.emit(events)
        elif self.text_log:
            for line in status.event_lines(self.state, events, prefix=""):
                self.out.write(line + "\n")
            if "text" in events:
                t = self.state.texts[-1]
                self.out.write("[%s] %s\n" % (t["source"], t["text"]))
            self.out.flush()
        if ("decision" in events or "destination" in events) and self.map is not None:
            self.map.update(self.state)
            n = len(self.state.decisions)
            if "decision" in events and self.args.png_every > 0 and n % self.args.png_every == 0:
                self.map.save(os.path.join(self.args.png_dir, "map-%04d.png" % n))
                self.frames += 1
            if self.args.map_window:
                self.map.show()

    def emit(self, events):
        snap = self.state.snapshot()
        snap["events"] = [e for e in events if e in JSON_EVENTS + ("final",)]
        self.out.write(json.dumps(snap) + "\n")
        self.out.flush()

    def save_map(self, name):
        if self.map is None:
            return None
        self.map.update(self.state)
        path = os.path.join(self.args.png_dir, name)
        self.map.save(path)
        return path

    def finish(self):
        """The last map frame and JSON line, once (at the end, or when stopped)."""
        if self.finished:
            return
        self.finished = True
        if self.map is not None and self.args.png_every > 0:
            self.save_map("map-final.png")
        if self.args.json:
            self.emit(["final"])


def interactive(args):
    return not (args.json or args.once) and sys.stdout.isatty() and sys.stdin.isatty()


# ----- live ------------------------------------------------------------------------------
def live(args, mapdata):
    from . import link as lk

    key = lk.read_key(args.signing_key) if args.signing_key else None
    state = GcsState(mapdata)
    # The views first: once the link is open, a SIGTERM always finds them to finish.
    views = Views(state, args, mapdata)
    link = lk.Link(args.connect, key=key, tlog=args.tlog)
    steps = parse_steps(args.do)
    target = lambda: state.vehicle[0] if state.vehicle else args.system  # noqa: E731

    def pump(timeout):
        end = time.monotonic() + timeout
        while True:
            now = time.monotonic()
            link.heartbeat(now)
            m = link.recv(max(0.0, min(0.1, end - now)))
            if m is not None:
                views.on_events(state.feed(m, time.monotonic()))
            if time.monotonic() >= end:
                return

    def send(verb):
        link.send(verb, target())
        state.command_sent(verb)

    try:
        if interactive(args):
            import curses

            verbs = {"s": "start", "h": "hold", "r": "resume"}

            def on_key(c):
                if c in verbs:
                    send(verbs[c])
                    return "sent %s%s" % (verbs[c], " (signed)" if key else "")
                if c == "m":
                    p = views.save_map("map-now.png")
                    return "wrote %s" % p if p else "no map (give --map-data or --mission/--policy)"
                return None

            curses.wrapper(lambda scr: status.run_curses(scr, pump, on_key, state))
            return 0
        return headless_live(args, state, views, steps, pump, send)
    finally:
        views.finish()
        link.close()


def headless_live(args, state, views, steps, pump, send):
    start = time.monotonic()
    deadline = start + args.timeout if args.timeout else None

    def expired():
        return deadline is not None and time.monotonic() > deadline

    def fail(why):
        views.finish()
        print("leeway-gcs: %s" % why, file=sys.stderr)
        return 1

    if args.once:
        while not (state.daemon_up() and state.vehicle is not None) and not expired():
            pump(0.2)
        # One more moment so rates and the first telemetry fill in.
        pump(0.5)
        print("\n".join(status.lines(state, time.monotonic())))
        return 0 if state.daemon_up() else fail("the daemon was not heard")
    # Wait for the daemon before commanding it.
    while steps and not state.daemon_up():
        if expired():
            return fail("timed out waiting for the daemon's heartbeat (a daemon with a signing "
                        "key hears and answers only signed ground stations: --signing-key)")
        pump(0.2)
    for kind, what in steps:
        if kind == "command":
            answer = None
            for _ in range(COMMAND_TRIES):
                before = len(state.acks)
                send(what)
                t_end = time.monotonic() + COMMAND_WAIT_S
                while len(state.acks) == before and time.monotonic() < t_end and not expired():
                    pump(0.1)
                if len(state.acks) > before:
                    answer = state.acks[-1]["result"]
                    if answer == "ACCEPTED":
                        break
                if expired():
                    break
            if answer != "ACCEPTED":
                return fail("%s: %s" % (what, "answered %s" % answer if answer else
                                        "no answer from the daemon (a signed link needs --signing-key)"))
        else:
            def met():
                if kind == "phase":
                    return state.phase == what
                return len(state.decisions) >= what

            while not met():
                if expired():
                    return fail("timed out waiting for %s=%s (phase %s, %d decisions)"
                                % (kind, what, state.phase, len(state.decisions)))
                pump(0.1)
    if not steps:
        # Watch until the timeout (or forever).
        while not expired():
            pump(0.2)
    views.finish()
    return 0


# ----- replay and summary ----------------------------------------------------------------
def replay_cmd(args, mapdata):
    state = GcsState(mapdata)
    views = Views(state, args, mapdata)
    if interactive(args):
        import curses

        msgs = tlog.messages(args.tlog)
        clock0 = [None]

        def pump(timeout):
            end = time.monotonic() + timeout
            for ts, m in msgs:
                if clock0[0] is None:
                    clock0[0] = (ts, time.monotonic())
                due = clock0[0][1] + (ts - clock0[0][0]) / args.speed if args.speed > 0 else 0
                while time.monotonic() < due and time.monotonic() < end:
                    time.sleep(min(0.05, due - time.monotonic()))
                views.on_events(state.feed(m, ts))
                if time.monotonic() >= end:
                    return
            time.sleep(max(0.0, end - time.monotonic()))

        def on_key(c):
            if c == "m":
                p = views.save_map("map-now.png")
                return "wrote %s" % p if p else "no map (give --map-data or --mission/--policy)"
            return "replay: commands are not sent"

        try:
            curses.wrapper(lambda scr: status.run_curses(scr, pump, on_key, state))
        finally:
            views.finish()
        return 0
    try:
        n = tlog.replay(args.tlog, state, speed=args.speed, on_events=views.on_events)
        if args.once:
            print("\n".join(status.lines(state, state.now)))
    finally:
        views.finish()
    if n == 0:
        print("leeway-gcs: %s holds no messages" % args.tlog, file=sys.stderr)
        return 1
    return 0


def summary_cmd(args, mapdata):
    if mapdata is None:
        raise Usage("summary needs the mission's map: --map-data F.json or --mission M --policy P")
    state = GcsState(mapdata)
    n = tlog.replay(args.tlog, state, speed=0)
    if n == 0:
        print("leeway-gcs: %s holds no messages" % args.tlog, file=sys.stderr)
        return 1
    why = summary.refusal(state)
    if why is not None:
        print("leeway-gcs: %s: %s" % (args.tlog, why), file=sys.stderr)
        return 1
    sys.stdout.write(summary.text(state))
    return 0


def parser(cmd):
    if cmd == "replay":
        p = argparse.ArgumentParser(prog="leeway-gcs replay", description="replay a tlog")
        p.add_argument("tlog")
        p.add_argument("--speed", type=float, default=1.0,
                       help="times the recorded rate (0: as fast as possible)")
        add_map_args(p)
        add_view_args(p)
        return p
    if cmd == "summary":
        p = argparse.ArgumentParser(prog="leeway-gcs summary",
                                    description="what `leeway demo` prints, from a tlog")
        p.add_argument("tlog")
        add_map_args(p)
        return p
    p = argparse.ArgumentParser(prog="leeway-gcs", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--connect", required=True, help="pymavlink address, e.g. udpout:127.0.0.1:14551")
    p.add_argument("--signing-key", help="MAVLink 2 signing key file (32 raw bytes or 64 hex digits)")
    p.add_argument("--tlog", help="record every message received to this tlog")
    p.add_argument("--do", help="steps, e.g. start,phase=goal or start,decisions=2,hold,phase=hold")
    p.add_argument("--timeout", type=float, default=0.0, help="give up after S wall seconds")
    p.add_argument("--system", type=int, default=1, help="the vehicle's system id until heard")
    add_map_args(p)
    add_view_args(p)
    return p


def check_map_window(args, mapdata, environ=os.environ):
    """`--map-window` needs the map and a display to put the window on: without one,
    matplotlib would fall back to drawing nowhere, and the user would see nothing and no
    reason. Say so and point at the headless way."""
    if not getattr(args, "map_window", False):
        return
    if mapdata is None:
        raise Usage("--map-window needs the mission's map: --map-data or --mission/--policy")
    if sys.platform.startswith("linux") and not (environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY")):
        raise Usage("--map-window needs a display (DISPLAY and WAYLAND_DISPLAY are unset); "
                    "without one use --png-every N to write map frames")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    cmd = argv[0] if argv and argv[0] in ("replay", "summary") else None
    args = parser(cmd).parse_args(argv[1:] if cmd else argv)
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, _stop)
    try:
        with tempfile.TemporaryDirectory(prefix="leeway-gcs-") as work:
            mapdata = load_map(args, work)
            if cmd == "summary":
                return summary_cmd(args, mapdata)
            if args.png_every < 0:
                raise Usage("--png-every must be 0 or more")
            if args.png_every and mapdata is None:
                raise Usage("--png-every needs the mission's map: --map-data or --mission/--policy")
            check_map_window(args, mapdata)
            if cmd == "replay":
                return replay_cmd(args, mapdata)
            return live(args, mapdata)
    except (Usage, md.MapDataError, tlog.TlogError, SigningKeyError) as e:
        print("leeway-gcs: %s" % e, file=sys.stderr)
        return 2
    except Stopped as e:
        return 128 + e.signum
    except BrokenPipeError:
        # The reader went away (`| head`): no traceback, and no second error when Python
        # flushes stdout at exit.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
