#!/usr/bin/env bash
# Re-flies the general results/ that the SITL flight controller's yaw-loop change moved (the
# feed-forward of the aerodynamic yaw moment and the PI limited together to the tail's
# authority, the integral reaching 5x further): every flight whose yaw PI saturated flies
# differently, on both presets and on the `ardupilot-blimp` profile. Summary of before and
# after: results/yaw-loop-refly.md.
#
#     LEEWAY=/path/to/leeway ./results/refly-yaw-loop.sh [GROUP...]
#
# GROUP is 1 (the terrain-safety set: results/refly-terrain-safety.sh), 2 (the sensitivity
# study, 100 seeds, and its fin-stall matrix) or 3 (replanning, the flow-wind matrices of both
# sites, the estimated-wind matrix); all three, in that order, by default. LEEWAY is the
# `leeway` binary (the `leeway-sitl` beside it flies, in-process and over UDP alike); unset,
# target/release/ is built first. Not here: results/sensitivity/air-data and
# results/identification (their own scripts), the ArduPilot binary's interop runs, and
# results/maunga-whau/flow/w-zero (a version-2 policy read by the build of its day: not a
# flight this build can make).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${LEEWAY:-}" ]; then
  cargo build --release --locked -p leeway -p leeway-sitl
fi
export LEEWAY=${LEEWAY:-target/release/leeway}
L=$LEEWAY
# Each line is its directory's command.txt, the binary aside.
PAPER_WINDS=uniform:0,uniform:0.2,uniform:0.4,terrain:0.4
PH_CFD=field:mission/paper-hills-cfd.vtk
MW_CFD=field:mission/maunga-whau-cfd.vtk

group1() {
  results/refly-terrain-safety.sh
}

group2() {
  SEEDS=100 results/sensitivity/run.sh
  $L eval mission/paper-hills.toml --starts I,II --winds $PAPER_WINDS --truth $PH_CFD \
    --rule paper,expected --seeds 100 --jitter 2 --jobs 2 -o results/sensitivity/fin-stall \
    --vary 'default + fin stall 25°:fins.stall_deg=25' \
    --vary 'realistic + fin stall 25°:vehicle=realistic;fins.stall_deg=25'
}

group3() {
  results/replanning/run.sh 30 2
  $L eval mission/paper-hills.toml --starts I,II --winds uniform:0.4,terrain:0.4,flow:0.4 \
    --rule paper,expected --truth $PH_CFD --seeds 100 --jitter 2 --jobs 1 \
    -o results/flow-validation/eval-paper-hills
  $L eval mission/paper-hills.toml --starts I,II --winds uniform:0.4,$PH_CFD \
    --rule paper,expected --truth $PH_CFD --seeds 100 --jitter 2 --jobs 1 \
    -o results/flow-validation/eval-paper-hills/field
  $L eval mission/maunga-whau.toml --starts I,II --winds uniform:0.4,terrain:0.4,flow:0.4 \
    --rule paper,expected --truth $MW_CFD --seeds 100 --jitter 2 --jobs 1 -o results/maunga-whau/flow
  $L eval mission/maunga-whau.toml --starts I,II --winds uniform:0.4,$MW_CFD \
    --rule paper,expected --truth $MW_CFD --seeds 100 --jitter 2 --jobs 1 -o results/maunga-whau/flow/field
  $L eval mission/paper-hills.toml --starts I,II --winds $PAPER_WINDS --truth $PH_CFD \
    --rule paper,expected --seeds 100 --jitter 2 --jobs 2 --no-wind-report -o results/eval-paper-hills-estimate
  $L eval mission/paper-hills.toml --starts I,II --winds $PAPER_WINDS --truth $PH_CFD \
    --rule paper,expected --seeds 0 --via udp --no-wind-report -o results/eval-paper-hills-estimate/nominal-udp
  # These directories keep their tables only: the figures are the commands' to regenerate.
  rm -f results/flow-validation/eval-paper-hills/*.png results/flow-validation/eval-paper-hills/field/*.png \
    results/maunga-whau/flow/field/*.png results/eval-paper-hills-estimate/nominal-udp/*.png
}

[ $# -gt 0 ] || set -- 1 2 3
for g in "$@"; do
  case $g in
    1) group1 ;;
    2) group2 ;;
    3) group3 ;;
    *) echo "refly-yaw-loop.sh: unknown group '$g' (1, 2 or 3)" >&2; exit 2 ;;
  esac
done
