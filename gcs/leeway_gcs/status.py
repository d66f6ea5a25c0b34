"""The status view: `lines(state)` is the text (PURE, what `--once` prints and the curses
screen shows); `run_curses` is the terminal loop that redraws it in place and reads the keys
s (start), h (hold), r (resume), m (save the map PNG), q (quit)."""
import math
import time

from . import schema as sch
from .state import VALUE_SHOWN

#: Values the view shows as lines of their own (phase, terrain), not as `name = value`.
SHOWN_AS_LINES = ("lw_phase", "lw_guard")

KEYS = "keys: s start  h hold  r resume  m save map  q quit"


def _f(v, fmt="%.1f", none="-"):
    return none if v is None or (isinstance(v, float) and math.isnan(v)) else fmt % v


def lines(state, now=None, extra=()):
    s = state
    now = s.now if now is None else now
    out = []
    link = "UP" if s.link_up(now) else ("DOWN" if s.last_rx is not None else "waiting")
    daemon = "UP" if s.daemon_up(now) else ("silent" if s.daemon_hb_at is not None else "not heard")
    total = sum(s.rates().values())
    out.append("leeway-gcs   link %s (%.0f msg/s)   daemon %s" % (link, total, daemon))
    top = sorted(s.rates().items(), key=lambda kv: -kv[1])[:8]
    out.append("rates        " + "  ".join("%s %.1f" % (k, v) for k, v in top))
    armed = {True: "ARMED", False: "disarmed", None: "-"}[s.armed]
    out.append("vehicle      mode %s  %s  %s" % (s.mode or "-", armed, s.system_status or "-"))
    if s.position is not None:
        x, y, z = s.position
        out.append(
            "position     x %.1f  y %.1f m  height %.1f m  above ground %s m  heading %s deg"
            % (x, y, -z, _f(s.agl(), "%.2f"), _f(s.yaw_deg, "%.0f"))
        )
    else:
        out.append("position     -")
    if s.wind is not None:
        w = s.wind
        towards = math.degrees(math.atan2(w[1], w[0])) % 360.0
        out.append("wind         %.2f m/s towards %.0f deg (measured)" % (math.hypot(*w), towards))
    else:
        out.append("wind         -")
    out.append("phase        %s" % (s.phase_text or s.phase or "-"))
    if s.destination() is not None:
        out.append("destination  %s" % destination_words(s))
    if s.guard is not None:
        out.append("terrain      %s%s" % (s.guard, "  (%s)" % s.guard_text if s.guard_text else ""))
    d = s.last_decision
    if d is not None:
        nxt = s.next_decision_in_s()
        df = d.df or [float("nan")] * 2
        pred = ""
        if d.predicted is not None:
            (px, py), cls = d.predicted
            pred = "  predicted end (%.0f, %.0f) %s" % (
                px, py, cls if isinstance(cls, str) else "cell %d,%d" % cls
            )
        elif d.daemon_predicted is not None:
            cls = d.daemon_predicted
            pred = "  predicted %s" % (cls if isinstance(cls, str) else "cell %d,%d" % cls)
        out.append(
            "decision     #%d at t=%.1f s: action %s  value %s  cell %s  df (%s, %s) m/s%s"
            % (len(s.decisions), d.time_s, _f(d.action, "%+.0f"), _f(d.get("lw_value"), "%.4f"),
               d.cell, _f(df[0], "%.2f"), _f(df[1], "%.2f"), pred)
        )
        out.append("next         %s" % ("in %.1f s" % nxt if nxt is not None else "-"))
    else:
        out.append("decision     -")
    known = set(sch.DECISION_NAMES)
    others = {k: v for k, v in s.values.items() if k not in known}
    if others:
        out.append("values       " + "  ".join("%s %g" % (k, v[0]) for k, v in sorted(others.items())))
    if s.params:
        out.append("params       " + "  ".join(
            "%s %g%s" % (k, v, " (%s)" % sch.param_meaning(k, v) if sch.param_meaning(k, v) else "")
            for k, v in sorted(s.params.items())))
    if s.last_ack is not None:
        a = s.last_ack
        out.append("answer       %s: %s" % (a["verb"], a["result"]))
    f = s.flight_summary()
    if s.flying:
        out.append(
            "flight       %.0f s, %.0f m flown, closest %s m, lowest %s m above ground%s"
            % (f["flight_time_s"], f["distance_m"], _f(f["closest_m"]), _f(f["min_agl_m"], "%.2f"),
               ", ENDED: " + f["ending"] if s.ended else "")
        )
    out.append("messages")
    for t in s.texts:
        out.append("  [%s %s] %s" % (t["source"], t["severity"].replace("MAV_SEVERITY_", ""), t["text"]))
    out.extend(extra)
    return out


def event_lines(state, events, prefix="leeway: "):
    """One line per event worth telling a person (phase, decision, answer, a value the
    schema does not know): the headless text output and the MAVProxy console's."""
    s = state
    out = []
    if "phase" in events:
        out.append("%sphase %s (%s)" % (prefix, s.phase, s.phase_text))
    if "guard" in events:
        out.append("%sterrain guard %s (%s)" % (prefix, s.guard, s.guard_text or "lw_guard"))
    if "ack" in events:
        out.append("%s%s: %s" % (prefix, s.last_ack["verb"], s.last_ack["result"]))
    if "decision" in events:
        d = s.decisions[-1]
        df = d.df or [float("nan")] * 2
        out.append("%sdecision #%d t=%.1f s action %s value %s cell %s df (%.2f, %.2f)"
                   % (prefix, len(s.decisions), d.time_s, _f(d.action, "%+.0f"),
                      _f(d.get("lw_value"), "%.4f"), d.cell, df[0], df[1]))
    if "destination" in events:
        out.append("%sdestination %s" % (prefix, destination_words(s)))
    if "value_changed" in events and s.last_value not in sch.DECISION_NAMES + list(SHOWN_AS_LINES):
        out.append("%s%s = %s" % (prefix, s.last_value, VALUE_SHOWN % s.values[s.last_value][0]))
    return out


def destination_words(s):
    """The destination in force and what it replaced, in words."""
    d = s.destination()
    if d is None:
        return "-"
    words = "(%.0f, %.0f) m" % tuple(d)
    if s.replans:
        before = s.destinations()[:-1]
        words += ", replanned%s" % (" (was %s)" % ", ".join("(%.0f, %.0f)" % tuple(b) for b in before)
                                   if before else "")
    return words


def run_curses(stdscr, pump, on_key, state, fps=5.0, note=lambda: []):
    """Redraw `lines(state)` in place until q; `pump(timeout)` reads the link for up to
    `timeout` seconds, `on_key(ch)` acts on a key and returns a message to show."""
    import curses

    curses.curs_set(0)
    stdscr.nodelay(True)
    message = ""
    while True:
        pump(1.0 / fps)
        ch = stdscr.getch()
        if ch != -1:
            c = chr(ch) if 0 <= ch < 256 else ""
            if c == "q":
                return
            message = on_key(c) or message
        stdscr.erase()
        h, w = stdscr.getmaxyx()
        text = lines(state, time.monotonic(), extra=note()) + ["", KEYS, message]
        for i, line in enumerate(text[: h - 1]):
            try:
                stdscr.addstr(i, 0, line[: w - 1])
            except curses.error:
                pass
        stdscr.refresh()
