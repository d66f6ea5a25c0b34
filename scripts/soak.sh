#!/usr/bin/env bash
# The soak (issue 17 point 5): one `leeway fly` process flies the paper mission again and
# again (starts I and II, turbulence, four seeds in turn) against the bundled SITL in
# lockstep at its top speed, each mission a freshly powered-up vehicle behind the same
# address, while a second ground station joins every third mission and leaves. Prints one CSV
# line per mission (the daemon's VmRSS, open fds, tlog size, the ending) and the totals (speed
# over real time, dropped messages, link counters, tlog frames); fails if a mission ends
# otherwise than when flown alone by a fresh daemon, if the fds move, if RSS grows past
# warm-up by 8 MB or more, if the tlog hand-off dropped frames, or if the daemon dropped one of
# its own messages or one it received (forwarded traffic it may shed, and counts).
#   SOAK_VEHICLE_HOURS=24 SOAK_WALL_MIN=45 scripts/soak.sh
set -euo pipefail
cd "$(dirname "$0")/.."
export SOAK_VEHICLE_HOURS="${SOAK_VEHICLE_HOURS:-24}"
export SOAK_WALL_MIN="${SOAK_WALL_MIN:-45}"
nice -n 10 cargo test --locked --release --test daemon soak_repeated_missions_in_lockstep -- \
    --ignored --nocapture --test-threads 1
