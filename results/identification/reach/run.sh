#!/bin/sh
# Reach rates with identified plans (issue 34, target 3): results/sensitivity's rows that
# matter (starts I, II; the terrain:0.4 planning wind; rules paper and expected; the CFD truth;
# 2 m jitter; SEEDS seeds, default 30) flown on the default and realistic SITL vehicles,
# planned once with the mission's vehicle (mission/paper-hills.toml) and once with that
# vehicle's identified file (results/identification/VARIANT.vehicle.toml, through a copy of
# the mission with `[vehicle] include = "../VARIANT.vehicle.toml"`). The variant labels are
# results/sensitivity/run.sh's, so every column flies the same seeds (same gusts, same start
# offsets). Run from the repository root after
# `cargo build --release -p leeway -p leeway-sitl`.
set -e
LEEWAY=${LEEWAY:-target/release/leeway}
DIR=results/identification/reach
SEEDS=${SEEDS:-30}
JOBS=${JOBS:-1}

# The mission with a vehicle file included: paper-hills.toml, its [vehicle] table given
# `include` (relative to this directory) and its name marking the plan as identified.
identified_mission() {
  sed -e "s|^name = \"paper-hills\"|name = \"paper-hills-$1-identified\"|" \
      -e "/^cruise_agl = /a include = \"../$1.vehicle.toml\"   # the identified vehicle file" \
      mission/paper-hills.toml > "$DIR/paper-hills-$1-identified.toml"
  "$LEEWAY" check "$DIR/paper-hills-$1-identified.toml" > /dev/null
}

fly() { # MISSION OUT VARY...
  m=$1; out=$2; shift 2
  nice "$LEEWAY" eval "$m" --starts I,II --winds terrain:0.4 \
    --truth field:mission/paper-hills-cfd.vtk --rule paper,expected \
    --seeds "$SEEDS" --jitter 2 --jobs "$JOBS" -o "$DIR/$out" "$@"
}

fly mission/paper-hills.toml mission-vehicle \
  --vary 'default:' --vary 'realistic:vehicle=realistic'
for v in default realistic; do
  identified_mission "$v"
done
fly "$DIR/paper-hills-default-identified.toml" default-identified --vary 'default:'
fly "$DIR/paper-hills-realistic-identified.toml" realistic-identified \
  --vary 'realistic:vehicle=realistic'

# Each file with its sway selected (the mission's [vehicle] sway_per_yaw_rate, the file's value).
with_sway() { # VARIANT VARY
  gain=$(sed -n 's/^sway_per_yaw_rate = \([-0-9.e]*\).*/\1/p' "results/identification/$1.vehicle.toml")
  sed -e "s|^name = \"paper-hills-$1-identified\"|name = \"paper-hills-$1-identified-sway\"|" \
      -e "/^include = /a sway_per_yaw_rate = $gain   # the file's, selected" \
      "$DIR/paper-hills-$1-identified.toml" > "$DIR/paper-hills-$1-identified-sway.toml"
  "$LEEWAY" check "$DIR/paper-hills-$1-identified-sway.toml" > /dev/null
  fly "$DIR/paper-hills-$1-identified-sway.toml" "$1-identified-sway" --vary "$2"
}
with_sway default 'default:'
with_sway realistic 'realistic:vehicle=realistic'
