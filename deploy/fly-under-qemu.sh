#!/usr/bin/env bash
# Fly the cross-built daemon: the aarch64 `leeway` under qemu-user against the x86 SITL.
#
#   deploy/fly-under-qemu.sh [--speedup N] [--out DIR] [TARGET]
#
# TARGET defaults to aarch64-unknown-linux-gnu (armv7-unknown-linux-gnueabihf works the same
# way). Steps, each of which stops the script with a message when it fails:
#   1. deploy/cross-build.sh --only leeway TARGET (installs the Debian cross toolchain and
#      qemu-user when they are missing; root is needed then);
#   2. the native release `leeway-sitl` and the `fly_measure` example (examples/fly_measure);
#   3. `leeway plan` of the paper mission UNDER EMULATION, timed (GNU time: wall, CPU, peak RSS);
#   4. `fly_measure --leeway WRAPPER`: the emulated daemon flies the paper mission from start I
#      against the native SITL over UDP on 127.0.0.1, to the goal; the table gives the decision
#      latency (telemetry in -> setpoint out), the setpoint cadence and the daemon's CPU time
#      and peak RSS — the emulator's, which includes the translation: an upper bound for a Pi
#      of the same clock (qemu-user runs several times slower than the hardware it emulates).
# Everything lands in DIR (default out/qemu-TARGET): plan.txt, fly.txt, the tlogs and logs.
# It runs outside the test command (the cross build takes minutes to an hour on two cores);
# its committed result is results/cross-build-qemu/README.md.
#
# Exit codes: 0 flown to the goal, 1 a step failed or the flight did not reach the goal,
# 2 bad arguments.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"
die() { # exit code, message
    local code="$1"
    shift
    printf 'fly-under-qemu.sh: %s\n' "$*" >&2
    exit "$code"
}
usage() { echo "usage: deploy/fly-under-qemu.sh [--speedup N] [--out DIR] [aarch64-unknown-linux-gnu|armv7-unknown-linux-gnueabihf]"; }

target=aarch64-unknown-linux-gnu
speedup=5
out=""
while (($#)); do
    case "$1" in
    --speedup)
        (($# >= 2)) || die 2 "--speedup needs a number"
        [[ "$2" =~ ^[0-9]+([.][0-9]+)?$ ]] || die 2 "--speedup $2: expected a positive number"
        speedup="$2"
        shift 2
        ;;
    --out)
        (($# >= 2)) || die 2 "--out needs a directory"
        out="$2"
        shift 2
        ;;
    -h | --help)
        usage
        exit 0
        ;;
    -*) die 2 "unknown option $1; $(usage)" ;;
    *)
        target="$1"
        shift
        ;;
    esac
done
case "$target" in
aarch64-unknown-linux-gnu) qemu=qemu-aarch64 triple=aarch64-linux-gnu loader=ld-linux-aarch64.so.1 ;;
armv7-unknown-linux-gnueabihf) qemu=qemu-arm triple=arm-linux-gnueabihf loader=ld-linux-armhf.so.3 ;;
*) die 2 "unknown target '$target'; $(usage)" ;;
esac
out="${out:-$repo/out/qemu-$target}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
target_dir="${CARGO_TARGET_DIR:-$repo/target}"

# ---- 1. the cross build (and the emulator) ----
if ! command -v "$qemu" >/dev/null; then
    [[ "$(id -u)" == 0 ]] || die 1 "$qemu is missing and installing it needs root: apt-get install qemu-user"
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q qemu-user
fi
if ! command -v /usr/bin/time >/dev/null; then
    [[ "$(id -u)" == 0 ]] || die 1 "GNU time is missing and installing it needs root: apt-get install time"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q time
fi
"$here/cross-build.sh" --only leeway "$target" || die 1 "the cross build failed"
# The emulated root, chosen as cross-build.sh chooses it (see there): the multiarch libc's
# loader when that libc is installed, else the cross toolchain's sysroot.
if [[ -e "/lib/$loader" ]]; then sysroot=/; else sysroot="/usr/$triple"; fi
emulated="$target_dir/$target/release/leeway"

# ---- 2. the native side ----
cd "$repo"
cargo build --release --locked -p leeway-sitl --bin leeway-sitl &&
    cargo build --release --locked -p leeway --example fly_measure ||
    die 1 "building the native SITL and fly_measure failed"
wrapper="$out/leeway-under-$qemu"
# exec keeps the pid, so fly_measure's /proc/PID figures are the emulator's own.
printf '#!/bin/sh\nexec %s -L %s %s "$@"\n' "$qemu" "$sysroot" "$emulated" >"$wrapper"
chmod +x "$wrapper"

# ---- 3. planning under emulation ----
{
    echo "\$ $qemu $emulated plan mission/paper-hills.toml"
    /usr/bin/time -f 'wall %e s, user %U s, system %S s, peak RSS %M kB' \
        "$wrapper" plan mission/paper-hills.toml -o "$out/paper-hills.policy" 2>&1
} | tee "$out/plan.txt" || die 1 "planning under $qemu failed: $out/plan.txt"

# ---- 4. the flight ----
{
    echo "\$ fly_measure --leeway $wrapper --mission mission/paper-hills.toml --start I --speedup $speedup"
    echo "target $target, $($qemu --version | head -1), host $(nproc) cores, $(uname -m)"
    "$target_dir/release/examples/fly_measure" --leeway "$wrapper" \
        --sitl "$target_dir/release/leeway-sitl" --mission mission/paper-hills.toml \
        --start I --speedup "$speedup" --max-time 1200 --out "$out/flight" 2>&1
} | tee "$out/fly.txt"
status="${PIPESTATUS[0]}"
((status == 0)) || die 1 "the flight under $qemu failed (exit $status): $out/fly.txt"
grep -q '"phase":"goal"\|phase.*[Gg]oal\|reached' "$out/fly.txt" ||
    die 1 "the flight under $qemu did not end at the goal: $out/fly.txt"
echo "flown to the goal under $qemu; results in $out (plan.txt, fly.txt)"
