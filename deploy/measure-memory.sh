#!/bin/bash
# Resident memory of the release `leeway fly`, from /proc/PID/status (VmRSS now, VmHWM peak):
#   1. idle on UDP, waiting for a flight controller that never answers;
#   2. idle on TCP, reconnecting with backoff to a server that is not there;
#   3. flying the paper mission from start I against the release `leeway-sitl` at 10x until
#      "goal reached".
# Build first: cargo build --release -p leeway --bin leeway -p leeway-sitl --bin leeway-sitl
# Usage: deploy/measure-memory.sh [SITL_UDP_PORT]   (binaries from $CARGO_TARGET_DIR or target/)
set -euo pipefail
cd "$(dirname "$0")/.."
R="${CARGO_TARGET_DIR:-target}/release"
PORT="${1:-14590}"
for b in leeway leeway-sitl; do
    [ -x "$R/$b" ] || { echo "measure-memory: $R/$b missing (build it first, see the header)" >&2; exit 2; }
done
D="$(mktemp -d)"
trap 'rm -rf "$D"' EXIT
M=mission/paper-hills.toml
"$R/leeway" plan "$M" --wind terrain:0.4 -o "$D/terrain.policy" >/dev/null 2>&1
rss() { grep -E '^(VmRSS|VmHWM)' "/proc/$1/status" | tr -s ' \t' ' ' | tr '\n' ' '; echo; }

"$R/leeway" fly --mission "$M" --policy "$D/terrain.policy" \
    --fc udpout:127.0.0.1:9 --gcs udpin:127.0.0.1:0 2>/dev/null &
P=$!
sleep 10
echo "idle, udp, after 10 s:          $(rss $P)"
kill -TERM $P; wait $P || true

"$R/leeway" fly --mission "$M" --policy "$D/terrain.policy" \
    --fc tcpout:127.0.0.1:9 --gcs tcpin:127.0.0.1:0 2>/dev/null &
P=$!
sleep 10
echo "idle, tcp retrying, after 10 s: $(rss $P)"
kill -TERM $P; wait $P || true

"$R/leeway-sitl" --mission "$M" --start I --wind analytic:0.4 \
    --listen "udpin:127.0.0.1:$PORT" --speedup 10 --max-time 600 >/dev/null 2>&1 &
S=$!
sleep 1
"$R/leeway" fly --mission "$M" --policy "$D/terrain.policy" \
    --fc "udpout:127.0.0.1:$PORT" --gcs udpin:127.0.0.1:0 --autostart --tlog "$D/fly.tlog" \
    2>"$D/fly.log" &
P=$!
for _ in $(seq 1 90); do
    sleep 1
    kill -0 $P 2>/dev/null || break
    grep -q "goal reached" "$D/fly.log" && break
done
echo "flying, at the goal:            $(rss $P)"
kill -TERM $P; wait $P || true
kill -TERM $S; wait $S || true
grep "stopped" "$D/fly.log" || { echo "measure-memory: the flight did not stop cleanly" >&2; exit 1; }
