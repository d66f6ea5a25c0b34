#!/usr/bin/env python3
"""Re-record tests/gcs/data (run from the repository with the venv's python, after
`cargo build --workspace --bins`): flies the paper mission from start I with target/debug's
`leeway-sitl` and `leeway fly`, watched by `leeway-gcs --tlog`, and writes
- flight-I.tlog: what the ground station received (the daemon's decisions and STATUSTEXTs,
  the vehicle telemetry it forwarded), as leeway-gcs records it;
- flight-I.decisions.json: the decisions as the daemon logged them (its JSON log lines);
- flight-I.summary.txt: the live view's summary at the end of the flight.
test_replay.py checks that the tlog replays to exactly these."""
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import conftest as c  # noqa: E402


def main():
    leeway = c.binary("LEEWAY_BIN", "leeway")
    sitl = c.binary("LEEWAY_SITL", "leeway-sitl")
    os.makedirs(c.DATA, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        policy = os.path.join(tmp, "p.policy")
        c.run([leeway, "plan", c.MISSION, "-o", policy], timeout=300)
        mapdoc = os.path.join(tmp, "map.json")
        c.run([leeway, "policy", "map", policy, "--mission", c.MISSION, "-o", mapdoc])
        f = c.Flight(leeway, sitl, policy)
        tlog = os.path.join(c.DATA, "flight-I.tlog")
        r = subprocess.run([c.gcs_cmd(), "--connect", f.connect, "--map-data", mapdoc, "--json",
                            "--do", "start,phase=goal", "--timeout", "300", "--tlog", tlog],
                           capture_output=True, text=True, timeout=400)
        log = f.stop()
        if r.returncode != 0:
            sys.exit("flight failed: %s" % r.stderr)
        final = json.loads(r.stdout.splitlines()[-1])
        decisions = c.daemon_decisions(log)
        if final["decisions"] != len(decisions):
            sys.exit("the ground station saw %d decisions, the daemon logged %d"
                     % (final["decisions"], len(decisions)))
        with open(os.path.join(c.DATA, "flight-I.decisions.json"), "w") as out:
            json.dump(decisions, out, indent=1)
            out.write("\n")
        from leeway_gcs import summary

        with open(os.path.join(c.DATA, "flight-I.summary.txt"), "w") as out:
            out.write(summary.format_flight(final["flight"]))
    print(open(os.path.join(c.DATA, "flight-I.summary.txt")).read(), end="")


if __name__ == "__main__":
    main()
