#!/bin/sh
# The air-data study of results/sensitivity/air-data/README.md: the realistic preset's
# terrain:0.4 rows (issue 39's table: starts I, II x rules paper, expected; CFD truth, Dryden
# turbulence, 2 m jitter, SEEDS seeds, default 30) flown with each --air-data mode on the same
# seeds, beside the same preset with perfect air data, the default vehicle, and the default
# vehicle with the single air-data factor. A mode `M+calibrate` flies mode M with the
# calibration manoeuvre before each mission (`--calibrate`). RULES (default paper,expected)
# and ROWS=realistic (the realistic preset alone; default all four vehicles) reduce the matrix;
# OUT (default this directory) is where each mode's directory goes. ROWS=bound flies the
# realistic preset's bound instead: the drawn bias handed to the calibration (the study's oracle,
# `oracle.air_data_bias=known`; modes calibrate and weigh only), the preset with no bias drawn
# (its noise left), and the oracle with a tail seven times stronger or with the flight
# controller's yaw-rate loop given four times the range (`controller.yaw_accel_max`). ROWS=fc
# flies the realistic preset as is and with that yaw-rate range, with and without its air data.
# Run from the repository root after `cargo build --release -p leeway -p leeway-sitl`.
set -e
LEEWAY=${LEEWAY:-target/release/leeway}
for dir in ${MODES:-off calibrate weigh}; do
  mode=${dir%+calibrate}
  set -- --vary 'realistic:vehicle=realistic'
  if [ "${ROWS:-all}" = bound ]; then
    set -- \
      --vary 'realistic, bias known (oracle):vehicle=realistic;oracle.air_data_bias=known' \
      --vary 'realistic, no bias:vehicle=realistic;air_data.bias_mps=0' \
      --vary 'realistic, bias known (oracle), tail 0.5 N:vehicle=realistic;oracle.air_data_bias=known;tail.force_max_n=0.5' \
      --vary 'realistic, bias known (oracle), yaw loop 0.03:vehicle=realistic;oracle.air_data_bias=known;controller.yaw_accel_max=0.03'
  elif [ "${ROWS:-all}" = fc ]; then
    set -- "$@" \
      --vary 'realistic, yaw loop 0.03:vehicle=realistic;controller.yaw_accel_max=0.03' \
      --vary 'realistic, perfect air data, yaw loop 0.03:vehicle=realistic;air_data.bias_mps=0;air_data.noise_mps=0;controller.yaw_accel_max=0.03'
  elif [ "${ROWS:-all}" != realistic ]; then
    set -- "$@" \
      --vary 'realistic, perfect air data:vehicle=realistic;air_data.bias_mps=0;air_data.noise_mps=0' \
      --vary 'default:' \
      --vary 'air data:air_data.bias_mps=0.1;air_data.noise_mps=0.05;air_data.noise_time_s=2'
  fi
  [ "$mode" != "$dir" ] && set -- "$@" --calibrate
  nice -n 19 "$LEEWAY" eval mission/paper-hills.toml --starts I,II --winds terrain:0.4 \
    --truth field:mission/paper-hills-cfd.vtk --rule "${RULES:-paper,expected}" \
    --seeds "${SEEDS:-30}" --jitter 2 --jobs 1 --air-data "$mode" \
    -o "${OUT:-results/sensitivity/air-data}/$dir" "$@"
done
