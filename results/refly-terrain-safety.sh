#!/usr/bin/env bash
# Re-flies the results/ that the terrain-safety change moved (the SITL's climb, the pilot's
# terrain look-ahead and clearance guard, the planner's climb check on maunga-whau): the real
# site at 5 m and 10 m cruise, the paper's matrix, the sensitivity study's default column and
# the ArduPilot interface's matrix, each with its nominal run. About 15 minutes on 2 cores.
#
#     ./results/refly-terrain-safety.sh
#
# LEEWAY=PATH flies with that binary (and the `leeway-sitl` beside it) instead of building
# target/release/ first.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${LEEWAY:-}" ]; then
  cargo build --release --locked -p leeway -p leeway-sitl
fi
L=${LEEWAY:-target/release/leeway}
MATRIX=(--starts I,II --winds uniform:0,uniform:0.2,uniform:0.4,terrain:0.4 --rule paper,expected)
MW=(--truth field:mission/maunga-whau-cfd.vtk)
PH=(--truth field:mission/paper-hills-cfd.vtk)

$L eval mission/maunga-whau.toml "${MATRIX[@]}" "${MW[@]}" --seeds 100 --jitter 2 --jobs 2 -o results/maunga-whau
$L eval mission/maunga-whau.toml "${MATRIX[@]}" "${MW[@]}" --seeds 0 --jobs 2 -o results/maunga-whau/nominal
$L eval mission/maunga-whau-10m.toml "${MATRIX[@]}" "${MW[@]}" --seeds 100 --jitter 2 --jobs 2 -o results/maunga-whau/cruise-10m
$L eval mission/paper-hills.toml "${MATRIX[@]}" "${PH[@]}" --seeds 100 --jitter 2 --jobs 2 -o results/paper-hills
$L eval mission/paper-hills.toml "${MATRIX[@]}" "${PH[@]}" --seeds 0 --jobs 2 -o results/paper-hills/nominal
$L eval mission/paper-hills.toml "${MATRIX[@]}" "${PH[@]}" --seeds 0 --via udp -o results/paper-hills/nominal-udp
$L eval mission/paper-hills.toml "${MATRIX[@]}" "${PH[@]}" --seeds 100 --jitter 2 --jobs 2 --vary default: -o results/sensitivity/default-terrain-safety
$L eval mission/paper-hills.toml "${MATRIX[@]}" "${PH[@]}" --seeds 30 --jitter 2 --jobs 2 --fc-profile ardupilot-blimp -o results/ardupilot-blimp/eval-paper-hills
$L eval mission/paper-hills.toml "${MATRIX[@]}" "${PH[@]}" --seeds 0 --jobs 1 --fc-profile ardupilot-blimp -o results/ardupilot-blimp/eval-paper-hills/nominal
$L eval mission/paper-hills.toml "${MATRIX[@]}" "${PH[@]}" --seeds 0 --jobs 1 --fc-profile ardupilot-blimp --via udp -o results/ardupilot-blimp/eval-paper-hills/nominal-udp
for r in ramp-5m-in-17m ramp-10m-in-35m ramp-6m-in-12m; do
  $L eval mission/ramps/$r.toml --starts north --winds uniform:0.6 --truth uniform:0.6:0:-0.1 \
    --rule paper,expected --seeds 20 --jitter 2 --jobs 2 -o results/ramps/$r
done
