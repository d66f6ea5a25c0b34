#!/bin/sh
# The air-data study of results/sensitivity/air-data/README.md: the realistic preset's
# terrain:0.4 rows (issue 39's table: starts I, II x rules paper, expected; CFD truth, Dryden
# turbulence, 2 m jitter, SEEDS seeds, default 30) flown with each --air-data mode on the same
# seeds, beside the same preset with perfect air data, the default vehicle, and the default
# vehicle with the single air-data factor. A mode `M+calibrate` flies mode M with the
# calibration manoeuvre before each mission (`--calibrate`). RULES (default paper,expected)
# and ROWS=realistic (the realistic preset alone; default all four vehicles) reduce the matrix;
# OUT (default this directory) is where each mode's directory goes.
# Run from the repository root after `cargo build --release -p leeway -p leeway-sitl`.
set -e
LEEWAY=${LEEWAY:-target/release/leeway}
for dir in ${MODES:-off calibrate weigh}; do
  mode=${dir%+calibrate}
  set -- --vary 'realistic:vehicle=realistic'
  if [ "${ROWS:-all}" != realistic ]; then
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
