#!/usr/bin/env bash
# The interop test against the real firmware (issue 14 point 4): ArduPilot's own Blimp SITL
# flown by `leeway fly --fc-profile ardupilot-blimp` over UDP, from arming to the goal cell.
#
#   scripts/interop-ardupilot.sh [PATH_TO_BLIMP_SITL]
#
# The SITL binary: the argument, else $ARDUPILOT_BLIMP_SITL, else ../shared/ardupilot/blimp;
# none found: it says so and exits 0 ("skipped"). Its defaults: blimp.parm beside the binary
# (or $ARDUPILOT_BLIMP_PARM). It plans mission/ardupilot-blimp-sitl.toml (sized for that
# vehicle: MAX_VEL_XY 0.2, no wind), starts the SITL in a fresh temporary directory on a free
# instance number (-I, so its fixed ports never collide with a parallel run) heading south,
# runs the daemon against it on a free loopback UDP port with a pymavlink ground station on
# another (scripts/interop_watch.py), and writes what it measured to $INTEROP_OUT (default
# results/ardupilot-blimp/interop/): summary.json (ending, flight time, decisions, height,
# closest distance, measured speed-up, the sticks the FC flew), track.csv, track.png and the
# logs. Bounded: $INTEROP_WALL_S wall seconds (default 240) and 600 s of vehicle time.
# Exit 0 when the goal cell was reached (or skipped), 1 otherwise.
# With INTEROP_TAKEOVER_AT=S the pilot's radio switches the SITL to MANUAL at S s of vehicle
# time (its simulated receiver's UDP port, 5501 + 10 I): the run passes when the daemon ends
# the flight and its one release frame gives the sticks back at once (scripts/interop_watch.py).
# With INTEROP_STATION_AT=S a second ground station takes the sticks at S s on the SITL's
# second MAVLink port (SERIAL1, TCP 5762 + 10 I), as system 255, which the daemon does not
# hear: the run passes when the daemon's stick watch ends the flight and leaves the station's
# override alone (scripts/interop_watch.py --station).
# With INTEROP_IDENTIFY=1 the daemon flies the identification script instead (`leeway fly
# --identify`): the run passes when the daemon says "identification done"; its tlog is kept as
# $INTEROP_OUT/identify.tlog and `leeway identify` on it is written to identify.txt.
# Environment: LEEWAY_BIN (default: builds target/debug/leeway), LEEWAY_PYTHON (default .venv,
# made by tests/pyenv.sh), INTEROP_SPEEDUP (default 10), INTEROP_RATE_SOURCE (the daemon's
# --rate-source; default `target`, the daemon's).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

SITL=${1:-${ARDUPILOT_BLIMP_SITL:-$ROOT/../shared/ardupilot/blimp}}
if [[ ! -x "$SITL" ]]; then
    echo "interop-ardupilot: skipped: no ArduPilot Blimp SITL found (argument, \$ARDUPILOT_BLIMP_SITL or ../shared/ardupilot/blimp)"
    exit 0
fi
SITL=$(cd "$(dirname "$SITL")" && pwd)/$(basename "$SITL")
PARM=${ARDUPILOT_BLIMP_PARM:-$(dirname "$SITL")/blimp.parm}
[[ -f "$PARM" ]] || { echo "interop-ardupilot: no defaults file $PARM (set ARDUPILOT_BLIMP_PARM)" >&2; exit 2; }
OUT=${INTEROP_OUT:-$ROOT/results/ardupilot-blimp/interop}
SPEEDUP=${INTEROP_SPEEDUP:-10}
WALL=${INTEROP_WALL_S:-240}
MISSION=$ROOT/mission/ardupilot-blimp-sitl.toml

PY=${LEEWAY_PYTHON:-$ROOT/.venv/bin/python}
[[ -x "$PY" ]] || PY=$(bash tests/pyenv.sh)
if [[ -z "${LEEWAY_BIN:-}" ]]; then
    cargo build --locked --bin leeway >&2
    LEEWAY_BIN=$ROOT/target/debug/leeway
fi

TMP=$(mktemp -d)
PIDS=()
cleanup() {
    for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
    for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
    rm -rf "$TMP"
}
trap cleanup EXIT

# A free instance number: its fixed ports (TCP 5760-5763 + 10 I, UDP 5501-5503 + 10 I,
# 9002-9005 + 10 I: SITL input, Irlock) all bindable now, and two free loopback UDP ports for our links.
read -r INSTANCE FC_PORT GCS_PORT < <("$PY" - <<'PY'
import random, socket
def free(kind, port):
    s = socket.socket(socket.AF_INET, kind)
    try:
        s.bind(("127.0.0.1", port)); return True
    except OSError:
        return False
    finally:
        s.close()
def any_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]; s.close(); return p
for _ in range(200):
    i = random.randint(10, 99)
    if all(free(socket.SOCK_STREAM, 5760 + 10 * i + k) for k in range(4)) and \
       all(free(socket.SOCK_DGRAM, 5501 + 10 * i + k) for k in range(3)) and \
       all(free(socket.SOCK_DGRAM, 9002 + 10 * i + k) for k in range(4)):
        print(i, any_port(), any_port()); break
PY
)
[[ -n "${INSTANCE:-}" ]] || { echo "interop-ardupilot: no free SITL instance number" >&2; exit 2; }
echo "interop-ardupilot: SITL $SITL (sha256 $(sha256sum "$SITL" | cut -c1-16)…), instance $INSTANCE, speed-up $SPEEDUP, fc udp $FC_PORT, gcs udp $GCS_PORT"

"$LEEWAY_BIN" plan "$MISSION" -o "$TMP/interop.policy" > "$TMP/plan.log" 2>&1

# The daemon listens first, so the SITL's first frames find it. SIM_Blimp has no ground and the
# mission cruises 2 m above its home, under the guard's 3 m floor (sized for our SITL's gondola):
# the interop flies without the guard.
timeout "$WALL" "$LEEWAY_BIN" fly --mission "$MISSION" --policy "$TMP/interop.policy" \
    --fc "udpin:127.0.0.1:$FC_PORT" --gcs "udpin:127.0.0.1:$GCS_PORT" \
    --fc-profile ardupilot-blimp ${INTEROP_RATE_SOURCE:+--rate-source "$INTEROP_RATE_SOURCE"} \
    --no-terrain-guard --autostart ${INTEROP_IDENTIFY:+--identify} --tlog "$TMP/fc.tlog" \
    > "$TMP/daemon.log" 2>&1 &
PIDS+=($!)
mkdir "$TMP/sitl"
(cd "$TMP/sitl" && exec timeout "$WALL" "$SITL" --model blimp --speedup "$SPEEDUP" -w -I "$INSTANCE" \
    --defaults "$PARM" --home -35.363261,149.165230,584,180 \
    --serial0 "udpclient:127.0.0.1:$FC_PORT") > "$TMP/sitl.log" 2>&1 &
PIDS+=($!)

set +e
TAKEOVER=()
[[ -n "${INTEROP_TAKEOVER_AT:-}" ]] && TAKEOVER=("$INTEROP_TAKEOVER_AT" $((5501 + 10 * INSTANCE)))
[[ -n "${INTEROP_STATION_AT:-}" ]] && TAKEOVER+=(--station "$INTEROP_STATION_AT" $((5762 + 10 * INSTANCE)))
VEHICLE_LIMIT=600
if [[ -n "${INTEROP_IDENTIFY:-}" ]]; then
    TAKEOVER+=(--identify)
    VEHICLE_LIMIT=2400
fi
MAVLINK20=1 "$PY" scripts/interop_watch.py "$GCS_PORT" "$TMP/out" "$WALL" "$VEHICLE_LIMIT" -24 0 "${TAKEOVER[@]}"
RESULT=$?
set -e
for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
PIDS=()

mkdir -p "$OUT"
for f in track.csv summary.json; do
    [[ -f "$TMP/out/$f" ]] && cp "$TMP/out/$f" "$OUT/$f.tmp" && mv "$OUT/$f.tmp" "$OUT/$f"
done
cp "$TMP/daemon.log" "$OUT/daemon.log.tmp" && mv "$OUT/daemon.log.tmp" "$OUT/daemon.log"
cp "$TMP/sitl.log" "$OUT/sitl.log.tmp" && mv "$OUT/sitl.log.tmp" "$OUT/sitl.log"
if [[ -n "${INTEROP_IDENTIFY:-}" ]]; then
    cp "$TMP/fc.tlog" "$OUT/identify.tlog.tmp" && mv "$OUT/identify.tlog.tmp" "$OUT/identify.tlog"
    "$LEEWAY_BIN" identify "$OUT/identify.tlog" > "$OUT/identify.txt" 2>&1 || true
fi
if [[ -f "$OUT/track.csv" ]]; then
    "$LEEWAY_BIN" plot track "$MISSION" --csv "$OUT/track.csv" --label "ArduPilot Blimp SITL" \
        -o "$OUT/track.png" || true
fi
if [[ -n "${INTEROP_IDENTIFY:-}" ]]; then
    if [[ $RESULT -eq 0 ]]; then
        echo "interop-ardupilot: identification DONE (tlog and leeway identify's reading in $OUT)"
    else
        echo "interop-ardupilot: FAILED: the identification flight did not end done (results and logs in $OUT)"
    fi
elif [[ -n "${INTEROP_STATION_AT:-}" ]]; then
    if [[ $RESULT -eq 0 ]]; then
        echo "interop-ardupilot: second station's sticks HONOURED: flight ended, their override left alone (results in $OUT)"
    else
        echo "interop-ardupilot: FAILED: the second station's override was not honoured as expected (results and logs in $OUT)"
    fi
elif [[ -n "${INTEROP_TAKEOVER_AT:-}" ]]; then
    if [[ $RESULT -eq 0 ]]; then
        echo "interop-ardupilot: pilot takeover HONOURED: flight ended, sticks released (results in $OUT)"
    else
        echo "interop-ardupilot: FAILED: pilot takeover not honoured as expected (results and logs in $OUT)"
    fi
elif [[ $RESULT -eq 0 ]]; then
    echo "interop-ardupilot: REACHED the goal cell (results in $OUT)"
else
    echo "interop-ardupilot: FAILED: goal not reached (results and logs in $OUT)"
fi
exit $RESULT
