"""PURE: the one-screen flight summary, in `leeway demo`'s words and layout (the Display of
DemoReport in src/cli/demo.rs). A flight whose destination was replanned is judged against
the destination in force (the last one): a line names it and the ones it replaced."""


def refusal(state):
    """Why a tlog fed to `state` cannot be summarised honestly, or None when it can: a flight
    is told only from what the daemon said (its texts and decisions), never guessed from the
    vehicle's telemetry alone."""
    said = state.daemon_counts
    if not said:
        return ("no message from the leeway daemon (component %d) in it: not a leeway flight, "
                "or a ground station that never heard the daemon" % state.component)
    if not (said["STATUSTEXT"] or said["NAMED_VALUE_FLOAT"]):
        return ("the daemon's setpoints and commands only, no decision and no text of its: a "
                "tlog of the flight-controller link by a daemon before its own tlog recorded "
                "what it publishes; summarise a ground station's tlog (leeway-gcs --tlog, "
                "MAVProxy's) instead")
    if not state.flying:
        return "no flight in it: the daemon never said 'flying' and made no decision"
    return None


def text(state):
    return format_flight(state.flight_summary())


def format_flight(s):
    """The summary of a `GcsState.flight_summary()` dict (also the `flight` of a JSON line)."""
    closest = float("inf") if s["closest_m"] is None else s["closest_m"]
    low = float("inf") if s["min_agl_m"] is None else s["min_agl_m"]
    lines = [
        "result       %s" % ("REACHED the destination" if s["reached"] else "did NOT reach the destination"),
        "ending       %s" % s["ending"],
        "flight time  %.0f s (vehicle time)" % s["flight_time_s"],
        "closest      %.1f m from the destination" % closest,
        "min height   %.2f m above ground" % low,
        "flown        %.0f m over ground, %d decisions" % (s["distance_m"], s["decisions"]),
    ]
    replans = s.get("replans") or []
    if replans:
        # Judged against the destination in force: the closest above is to the last one.
        before = s.get("destinations", [])[:-1]
        lines.insert(1, "destination  (%.0f, %.0f) m, replanned %d time%s in flight%s" % (
            replans[-1]["xy"][0], replans[-1]["xy"][1], len(replans),
            "" if len(replans) == 1 else "s",
            " (before: %s)" % ", ".join("(%.0f, %.0f)" % tuple(d) for d in before) if before else ""))
    return "\n".join(lines) + "\n"
