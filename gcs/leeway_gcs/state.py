"""PURE: a ground station's picture of a leeway flight, fed one MAVLink message at a time.

No sockets and no clock: `feed(msg, now)` takes a pymavlink message and the time it arrived
(wall seconds live, the tlog's timestamps in a replay), and returns the events it caused
("phase", "decision", "ack", "text", "param", "value", "value_changed", "guard",
"destination") for a view to react to. The live
view, the replay, the summary, the map and the MAVProxy module all read this one class.

The track and the summary follow `leeway demo`'s ground station (src/cli/demo.rs): the track
is the vehicle's LOCAL_POSITION_NED from the start of the flight (the daemon's "flying", its
first decision, or in the daemon's own tlog its first setpoint) until it enters the goal cell, or until the flight ends another way (a
crash, a hold, a failsafe); a "flying" after a hold (a resume) reopens it.

The destination follows the daemon: a replan switched in (its `replanned: (x, y) …` text and
its `lw_goal_x`, `lw_goal_y` values) moves it. From then on the goal cell is the new
destination's, the closest approach is measured against it, and the track ends when the
vehicle enters its cell; the destinations it replaced are kept (`destinations`) for the map.

Whatever the daemon publishes beyond what this module knows is still kept and shown: every
NAMED_VALUE_FLOAT by name (`values`), every STATUSTEXT (`texts`), every parameter (`params`).
"""
import collections
import math
import re

from pymavlink import mavutil

from . import schema as sch

mavlink = mavutil.mavlink

#: How long after the last message the link still counts as up, s.
# The terrain guard's state value (0 clear, 1 climbing) and the start of its texts (schema).
GUARD_NAME = "lw_guard"
GUARD_TEXT = "terrain guard: "
LINK_TIMEOUT_S = 3.0
#: The values a replan switched in publishes its new destination in (local x, y, m).
GOAL_NAMES = ("lw_goal_x", "lw_goal_y")
#: How the status shows a phase known only from lw_phase.
PHASE_WORDS = {"idle": "waiting for start", "engaging": "engaging", "flying": "flying",
               "hold": "holding", "failsafe": "failsafe", "override": "pilot override",
               "refused": "refused"}
#: The text of a replan switched in that names its destination (a wind replan keeps it).
REPLANNED_TEXT = re.compile(r"^replanned: \((-?[\d.]+), (-?[\d.]+)\)")
#: A destination this close to the one in force is the same switch said twice (the text
#: rounds to the metre, the values do not), m.
SAME_DESTINATION_M = 1.0
#: How a value is shown in a line of the log (and compared for a change worth a line).
VALUE_SHOWN = "%.3g"
#: The daemon's phase value (lw_phase) as the phase its texts name.
PHASE_NAME = "lw_phase"


def _enum_name(enum, value):
    e = mavlink.enums.get(enum, {}).get(value)
    return e.name if e is not None else str(value)



#: WGS84's semi-major axis (m) and first eccentricity squared.
_WGS84_A, _WGS84_E2 = 6378137.0, 6.69437999014e-3


def site_local(site, lat_deg, lon_deg):
    """The mission's (x north, y east) metres of a latitude and longitude about the map's
    site: the tangent plane at the anchor, by the local radii of curvature (within a
    centimetre of leeway's exact geodesy over a few kilometres)."""
    phi = math.radians(site["lat_deg"])
    w = math.sqrt(1.0 - _WGS84_E2 * math.sin(phi) ** 2)
    meridian = _WGS84_A * (1.0 - _WGS84_E2) / w ** 3
    normal = _WGS84_A / w
    x = math.radians(lat_deg - site["lat_deg"]) * meridian
    y = math.radians(lon_deg - site["lon_deg"]) * normal * math.cos(phi)
    return x, y

class Decision:
    """One decision as the daemon published it (its NAMED_VALUE_FLOATs of one time stamp)."""

    def __init__(self, time_s):
        self.time_s = time_s
        self.values = {}
        #: The vehicle's position when the decision arrived (x north, y east), if known.
        self.at_xy = None
        #: ((x, y), class) of the predicted end point, with map data: the class is the
        #: daemon's own s'_e when it published one (lw_pcls), else the map's reckoning.
        self.predicted = None

    def get(self, name, default=None):
        return self.values.get(name, default)

    @property
    def action(self):
        return self.get("lw_action")

    @property
    def cell(self):
        c = [self.get(n) for n in ("lw_ix", "lw_iy", "lw_ipsi", "lw_irate")]
        return None if None in c else [int(round(v)) for v in c]

    @property
    def daemon_predicted(self):
        """The daemon's s'_e class: (ix, iy) for a cell, 'goal', 'out' or 'obstacle'; None
        when this decision did not carry one (a daemon older than lw_pcls)."""
        cls = self.get("lw_pcls")
        if cls is None:
            return None
        word = sch.value_codes("lw_pcls").get(int(round(cls)))
        if word == "cell":
            c = [self.get(n) for n in ("lw_pix", "lw_piy")]
            return None if None in c else (int(round(c[0])), int(round(c[1])))
        return word

    @property
    def df(self):
        d = [self.get("lw_df_x"), self.get("lw_df_y")]
        return None if None in d else d

    def to_dict(self):
        return {
            "time_s": self.time_s,
            "values": dict(self.values),
            "at_xy": self.at_xy,
            "predicted": None
            if self.predicted is None
            else {"xy": self.predicted[0], "cell": self.predicted[1]},
        }


class GcsState:
    def __init__(self, mapdata=None, schema=None, text_history=8, rate_window_s=5.0):
        self.map = mapdata
        self.schema = schema or sch.SCHEMA
        self.component = self.schema["component"]
        self.decision_names = [
            v["name"] for v in self.schema["named_value_float"] if v["group"] == "decision"
        ]
        self.rate_window_s = rate_window_s
        self._arrivals = collections.defaultdict(collections.deque)
        self.counts = collections.Counter()
        #: Messages from the daemon itself (component 191), by type.
        self.daemon_counts = collections.Counter()
        self.last_rx = None
        self.now = None
        # The vehicle (the flight controller behind the daemon).
        self.vehicle = None  # (system, component)
        self.vehicle_hb = None
        self.vehicle_hb_at = None
        self.mode = None
        self.armed = None
        self.system_status = None
        self.position = None  # (x, y, z) local NED
        self.vehicle_time_s = None
        self.yaw_deg = None
        self.yaw_rate_deg_s = None
        self.wind = None  # measured, towards (north, east), m/s
        # The daemon.
        self.daemon_hb_at = None
        self.phase = None
        self.phase_text = None
        # The terrain guard: "clear" or "climbing" (from lw_guard or its texts), its last text.
        self.guard = None
        self.guard_text = None
        self.texts = collections.deque(maxlen=text_history)
        self.all_texts = []
        self.values = {}  # every NAMED_VALUE_FLOAT from the daemon: name -> (value, time_s)
        self.last_value = None  # the name of the latest one
        self.params = {}
        self.decisions = []
        self._current = None
        self.pending = {}  # command id -> verb sent
        self.last_ack = None  # {"verb", "command", "result", "time"}
        self.acks = []
        # The flight, as `leeway demo` summarises it.
        self.flying = False
        self.ending = "time limit"
        self.ended = False
        self.reached = False
        self.crashed = False
        self.entered_goal = False
        self.track = []  # (t_s, x, y, agl or None)
        self.distance_m = 0.0
        self.closest_m = math.inf
        self.min_agl_m = math.inf
        self.flight_decisions = 0
        #: Destinations switched in by replans: {"xy", "vehicle_time_s", "closest_m"} in
        #: order, the last one in force (empty: the mission's, from the map).
        self.replans = []
        #: With a sited map: mission position minus the flight controller's local one
        #: (x, y, z), learnt from GLOBAL_POSITION_INT (None until then).
        self.frame_offset = None
        self._global = None
        self._local = None
        self._from_origin = False

    # ----- feeding -------------------------------------------------------------------------
    def command_sent(self, verb, now=None):
        """Note that we sent `verb` (start, hold, resume), so that its ack is named."""
        c = sch.COMMANDS[verb]
        self.pending[c["command"]] = verb

    def feed(self, msg, now):
        t = msg.get_type()
        if t == "BAD_DATA":
            return []
        self.now = now
        self.last_rx = now
        self.counts[t] += 1
        q = self._arrivals[t]
        q.append(now)
        while q and q[0] < now - self.rate_window_s:
            q.popleft()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if self._is_daemon(src):
            self.daemon_counts[t] += 1
        handler = getattr(self, "_on_" + t.lower(), None)
        return handler(msg, src, now) if handler else []

    def _is_daemon(self, src):
        return src[1] == self.component

    def _is_vehicle(self, src):
        return self.vehicle is not None and src == self.vehicle

    def _on_heartbeat(self, m, src, now):
        if self._is_daemon(src):
            self.daemon_hb_at = now
            return []
        if m.type in (mavlink.MAV_TYPE_GCS, mavlink.MAV_TYPE_ONBOARD_CONTROLLER):
            return []
        if m.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
            return []
        self.vehicle = src
        self.vehicle_hb = m
        self.vehicle_hb_at = now
        self.mode = mavutil.mode_string_v10(m)
        self.armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        self.system_status = _enum_name("MAV_STATE", m.system_status)
        if m.system_status == mavlink.MAV_STATE_EMERGENCY and not self.ended and self.flying:
            self._end("vehicle emergency (crashed)", crashed=True)
            return ["phase"]
        return []

    def _vehicle_msg(self, src):
        # Before the vehicle's heartbeat, accept component 1 (every flight controller's).
        return self._is_vehicle(src) or (self.vehicle is None and src[1] == 1)

    def _on_global_position_int(self, m, src, now):
        if not self._vehicle_msg(src):
            return []
        self._global = (m.time_boot_ms, m.lat * 1e-7, m.lon * 1e-7, m.alt / 1000.0)
        self._learn_frame_offset()
        return []

    def _on_gps_global_origin(self, m, src, now):
        # The EKF origin itself ties the frames exactly; it overrides an offset learnt from
        # a pair of positions.
        site = None if self.map is None else getattr(self.map, "site", None)
        lat, lon, alt = m.latitude * 1e-7, m.longitude * 1e-7, m.altitude / 1000.0
        if site is not None and abs(lat) <= 90.0 and abs(lon) <= 180.0:
            x, y = site_local(site, lat, lon)
            self.frame_offset = (x, y, -alt)
            self._from_origin = True
        return []

    def _learn_frame_offset(self):
        """With a sited map, the flight controller's local frame (about its EKF origin) is
        tied to the mission's (about the site's anchor, heights above sea level) by one
        offset, read from a GLOBAL_POSITION_INT and the LOCAL_POSITION_NED nearest it (carried
        to its instant by its velocity; ArduPilot and the bundled SITL make the one from the
        other)."""
        site = None if self.map is None else getattr(self.map, "site", None)
        if site is None or self._global is None or self._local is None:
            return
        if self.frame_offset is not None:
            return  # an EKF origin is set once: so is the offset
        (tg, lat, lon, alt), (tl, lx, ly, lz, v) = self._global, self._local
        dt = (tg - tl) / 1000.0
        if abs(dt) > 1.0 or not (abs(lat) <= 90.0 and abs(lon) <= 180.0) or (lat, lon) == (0.0, 0.0):
            return
        # The local position carried to the global one's instant by its own velocity.
        lx, ly, lz = lx + v[0] * dt, ly + v[1] * dt, lz + v[2] * dt
        x, y = site_local(site, lat, lon)
        self.frame_offset = (x - lx, y - ly, -alt - lz)

    def _on_local_position_ned(self, m, src, now):
        if not self._vehicle_msg(src):
            return []
        x, y, z = float(m.x), float(m.y), float(m.z)
        self._local = (m.time_boot_ms, x, y, z, (float(m.vx), float(m.vy), float(m.vz)))
        self._learn_frame_offset()
        if self.map is not None and getattr(self.map, "site", None) is not None:
            if self.frame_offset is None:
                # Not placed on the mission yet: no track, no heights, until it is.
                self.vehicle_time_s = m.time_boot_ms / 1000.0
                return []
            dx, dy, dz = self.frame_offset
            x, y, z = x + dx, y + dy, z + dz
        self.position = (x, y, z)
        self.vehicle_time_s = m.time_boot_ms / 1000.0
        if not self.flying or self.entered_goal or (self.ended and not self.reached):
            return []
        agl = self.agl()
        if self.map is not None:
            self.entered_goal = self.map.in_goal(x, y, self.goal_cell())
        d = self.destination()
        if d is not None:
            self.closest_m = min(self.closest_m, math.hypot(x - d[0], y - d[1]))
        if self.track:
            _, px, py, _ = self.track[-1]
            self.distance_m += math.hypot(x - px, y - py)
        if agl is not None:
            self.min_agl_m = min(self.min_agl_m, agl)
        self.track.append((self.vehicle_time_s, x, y, agl))
        return ["track"]

    def _on_attitude(self, m, src, now):
        if self._vehicle_msg(src):
            self.yaw_deg = math.degrees(m.yaw) % 360.0
            self.yaw_rate_deg_s = math.degrees(m.yawspeed)
            self.vehicle_time_s = m.time_boot_ms / 1000.0
        return []

    def _on_wind_cov(self, m, src, now):
        if self._vehicle_msg(src):
            self.wind = (float(m.wind_x), float(m.wind_y))
        return []

    def _on_set_position_target_local_ned(self, m, src, now):
        # In the daemon's own tlog (its flight-controller link) there are no decisions or
        # STATUSTEXTs of its own: its first setpoint is the start of the flight.
        if self._is_daemon(src) and not self.flying:
            self._fly()
        return []

    def _on_statustext(self, m, src, now):
        text = m.text.rstrip("\x00") if isinstance(m.text, str) else str(m.text)
        entry = {
            "time": now,
            "vehicle_time_s": self.vehicle_time_s,
            "source": "daemon" if self._is_daemon(src) else "vehicle",
            "severity": _enum_name("MAV_SEVERITY", m.severity),
            "text": text,
        }
        self.texts.append(entry)
        self.all_texts.append(entry)
        events = ["text"]
        kind = sch.classify_text(text, self.schema) if self._is_daemon(src) else None
        if kind is not None and kind["phase"] is not None:
            self.phase = kind["phase"]
            self.phase_text = text
            events.append("phase")
            if kind["phase"] == "flying":
                self._fly()
        if self._is_daemon(src) and text.startswith(GUARD_TEXT):
            self.guard = "climbing" if text.endswith("climbing") else "clear"
            self.guard_text = text
            events.append("guard")
        if self._is_daemon(src):
            m_goal = REPLANNED_TEXT.match(text)
            if m_goal:
                events += self._switch_destination((float(m_goal[1]), float(m_goal[2])))
        self._ending_from_text(text, src)
        return events

    # ----- the destination -----------------------------------------------------------------
    def destination(self):
        """The destination in force (x, y), m: the last replan's, else the mission's (with
        map data), else None."""
        if self.replans:
            return self.replans[-1]["xy"]
        return None if self.map is None else self.map.destination

    def goal_cell(self):
        """The x-y goal cell in force: the replanned destination's cell, else the mission's
        (None without map data)."""
        if self.map is None:
            return None
        if self.replans:
            return self.map.cell_of(*self.replans[-1]["xy"])
        return self.map.goal_cell

    def destinations(self):
        """Every destination of the flight so far, oldest first: the mission's (with map
        data) and each replan's; the last is in force."""
        out = [] if self.map is None else [tuple(self.map.destination)]
        return out + [r["xy"] for r in self.replans]

    def _switch_destination(self, xy):
        """A replan switched in with destination `xy`. The text (metres) and the values
        (exact) say the same switch: the second refines the first."""
        if self.replans and math.dist(self.replans[-1]["xy"], xy) <= SAME_DESTINATION_M:
            self.replans[-1]["xy"] = xy
            return []
        old = self.destination()
        if old is not None and math.dist(old, xy) <= SAME_DESTINATION_M and not self.replans:
            # The mission's own destination announced (a restart): nothing moves.
            return []
        self.replans.append({"xy": xy, "vehicle_time_s": self.vehicle_time_s,
                             "closest_m": None if math.isinf(self.closest_m) else self.closest_m})
        # The closest approach is to the destination in force; a goal cell entered was the
        # old one's.
        self.closest_m = math.inf
        self.entered_goal = False
        if self.position is not None and self.flying and not self.ended:
            x, y = self.position[0], self.position[1]
            self.closest_m = math.hypot(x - xy[0], y - xy[1])
        return ["destination"]

    def _fly(self):
        if not self.flying or self.ended:
            self.flying = True
            self.ended = False
            self.ending = "time limit"
            # A flight on after a hold: the goal cell counts when entered again.
            self.entered_goal = False

    def _end(self, ending, reached=False, crashed=False):
        self.ending = ending
        self.ended = True
        self.reached = self.reached or reached
        self.crashed = self.crashed or crashed

    def _ending_from_text(self, text, src):
        """As `leeway demo` reads a flight's end from its STATUSTEXTs."""
        if self.ended or not self.flying:
            return
        lower = text.lower()
        if "goal reached" in lower:
            self._end(text, reached=True)
        elif "crash" in lower:
            self._end(text, crashed=True)
        elif self._is_daemon(src) and lower.startswith(("hold", "failsafe", "pilot override", "refused:")):
            self._end(text)

    def _on_named_value_float(self, m, src, now):
        if not self._is_daemon(src):
            return []
        name = m.name.rstrip("\x00") if isinstance(m.name, str) else str(m.name)
        t = m.time_boot_ms / 1000.0
        before = self.values.get(name)
        self.values[name] = (float(m.value), t)
        self.last_value = name
        events = ["value"]
        # Most values repeat once a second: a view tells a person of them on change only
        # (as shown, three significant digits).
        if before is None or VALUE_SHOWN % before[0] != VALUE_SHOWN % m.value:
            events.append("value_changed")
        if name == GUARD_NAME:
            guard = "climbing" if m.value >= 0.5 else "clear"
            if guard != self.guard:
                self.guard = guard
                events.append("guard")
        if name == GOAL_NAMES[1]:
            gx = self.values.get(GOAL_NAMES[0])
            if gx is not None and abs(gx[1] - t) < 1e-6 and math.isfinite(gx[0]) and math.isfinite(m.value):
                events += self._switch_destination((gx[0], float(m.value)))
        if name == PHASE_NAME:
            events += self._phase_from_value(m.value)
        if name not in self.decision_names:
            return events
        if name == self.decision_names[0]:
            events += self._close_decision()
            self._current = Decision(t)
            if not self.flying:
                self._fly()
            if not self.ended:
                self.flight_decisions += 1
        if self._current is not None and abs(self._current.time_s - t) < 1e-6:
            self._current.values[name] = float(m.value)
            if all(n in self._current.values for n in self.decision_names):
                events += self._close_decision()
        return events

    def _phase_from_value(self, value):
        """The phase from lw_phase when no text has said it (a ground station that joined
        after the daemon's phase text) or when it says another phase than the text did."""
        word = sch.value_codes(PHASE_NAME, self.schema).get(int(round(value)))
        if word is None:
            return []
        shown = "hold" if self.phase == "goal" else self.phase
        if self.phase is not None and (shown == word or self.phase == "stopped"):
            return []
        self.phase = word
        self.phase_text = "%s (lw_phase %d)" % (PHASE_WORDS.get(word, word), int(round(value)))
        return ["phase"]

    def _close_decision(self):
        d, self._current = self._current, None
        if d is None:
            return []
        if self.position is not None:
            d.at_xy = (self.position[0], self.position[1])
        if self.map is not None and d.at_xy is not None and d.cell and d.df and d.action is not None:
            goal = self.goal_cell()
            d.predicted = self.map.predicted_end(d.cell, d.action, d.df, d.at_xy, goal)
            ours = d.daemon_predicted
            if d.predicted is not None and ours is not None and ours != d.predicted[1]:
                # The daemon integrates from the measured point, the map from the cell's
                # centre: near an edge they name neighbours. The daemon's cell is the one it
                # decided on; draw the end point in it.
                d.predicted = (self.map.class_point(ours, d.predicted[0], goal), ours)
        self.decisions.append(d)
        return ["decision"]

    def _on_command_ack(self, m, src, now):
        if not self._is_daemon(src) or m.command not in self.pending:
            return []
        verb = self.pending[m.command]
        self.last_ack = {
            "verb": verb,
            "command": m.command,
            "result": _enum_name("MAV_RESULT", m.result).replace("MAV_RESULT_", ""),
            "time": now,
        }
        self.acks.append(self.last_ack)
        return ["ack"]

    def _on_param_value(self, m, src, now):
        if not self._is_daemon(src):
            return []
        name = m.param_id.rstrip("\x00") if isinstance(m.param_id, str) else str(m.param_id)
        self.params[name] = float(m.param_value)
        return ["param"]

    # ----- reading -------------------------------------------------------------------------
    def rates(self):
        """Messages per second of each type over the last `rate_window_s` (of `now`)."""
        if self.now is None:
            return {}
        out = {}
        for t, q in self._arrivals.items():
            n = sum(1 for a in q if a >= self.now - self.rate_window_s)
            if n:
                out[t] = n / self.rate_window_s
        return out

    def link_up(self, now=None):
        now = self.now if now is None else now
        return self.last_rx is not None and now - self.last_rx < LINK_TIMEOUT_S

    def daemon_up(self, now=None):
        now = self.now if now is None else now
        return self.daemon_hb_at is not None and now - self.daemon_hb_at < LINK_TIMEOUT_S

    def agl(self):
        if self.position is None or self.map is None:
            return None
        x, y, z = self.position
        return -z - self.map.height(x, y)

    @property
    def last_decision(self):
        if self._current is not None and self._current.action is not None:
            return self._current
        return self.decisions[-1] if self.decisions else None

    def period_s(self):
        if self.map is not None:
            return self.map.period_s
        if len(self.decisions) >= 2:
            return self.decisions[-1].time_s - self.decisions[-2].time_s
        return None

    def next_decision_in_s(self):
        """Vehicle seconds to the next decision while flying, else None."""
        d, p = self.last_decision, self.period_s()
        if self.phase != "flying" or d is None or p is None or self.vehicle_time_s is None:
            return None
        return max(0.0, d.time_s + p - self.vehicle_time_s)

    def flight_time_s(self):
        return self.track[-1][0] - self.track[0][0] if self.track else 0.0

    def snapshot(self):
        """Everything, as plain JSON-able data (the headless `--json` line)."""
        d = self.last_decision
        return {
            "link_up": self.link_up(),
            "daemon_up": self.daemon_up(),
            "rates": {k: round(v, 2) for k, v in sorted(self.rates().items())},
            "counts": dict(self.counts),
            "vehicle": {
                "id": self.vehicle,
                "mode": self.mode,
                "armed": self.armed,
                "status": self.system_status,
                "position": self.position,
                "time_s": self.vehicle_time_s,
                "yaw_deg": self.yaw_deg,
                "wind": self.wind,
                "agl_m": self.agl(),
            },
            "phase": self.phase,
            "phase_text": self.phase_text,
            "guard": self.guard,
            "guard_text": self.guard_text,
            "texts": [t["text"] for t in self.texts],
            "decision": None if d is None else d.to_dict(),
            "decisions": len(self.decisions),
            "next_decision_in_s": self.next_decision_in_s(),
            "values": {k: v[0] for k, v in sorted(self.values.items())},
            "params": dict(sorted(self.params.items())),
            "last_ack": self.last_ack,
            "destination": self.destination(),
            "flight": self.flight_summary(),
        }

    def flight_summary(self):
        return {
            "reached": self.reached,
            "crashed": self.crashed,
            "ending": self.ending,
            "flight_time_s": self.flight_time_s(),
            "closest_m": None if math.isinf(self.closest_m) else self.closest_m,
            "min_agl_m": None if math.isinf(self.min_agl_m) else self.min_agl_m,
            "distance_m": self.distance_m,
            "decisions": self.flight_decisions,
            "track_points": len(self.track),
            "destination": self.destination(),
            "destinations": self.destinations(),
            "replans": [dict(r) for r in self.replans],
        }
