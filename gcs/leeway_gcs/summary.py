"""PURE: the one-screen flight summary, in `leeway demo`'s words and layout (the Display of
DemoReport in src/cli/demo.rs)."""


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
    return "\n".join(lines) + "\n"
