#!/bin/sh
# The sensitivity study of results/sensitivity/README.md: the paper matrix (SEEDS seeds, default 20;
# SEEDS=100 for the full matrix,
# turbulence, 2 m jitter, the CFD truth wind) flown once per vehicle variant, one factor at a
# time on the default vehicle, and the realistic preset as a whole. Run from the repository root
# after `cargo build --release -p leeway -p leeway-sitl`.
set -e
LEEWAY=${LEEWAY:-target/release/leeway}
"$LEEWAY" eval mission/paper-hills.toml --starts I,II \
  --winds uniform:0,uniform:0.2,uniform:0.4,terrain:0.4 \
  --truth field:mission/paper-hills-cfd.vtk --rule paper,expected \
  --seeds ${SEEDS:-20} --jitter 2 --jobs 2 -o results/sensitivity \
  --vary 'default:' \
  --vary 'tail 0.1 N:tail.force_max_n=0.1;controller.yaw_accel_max=0.01097' \
  --vary 'tail 0.05 N:tail.force_max_n=0.05;controller.yaw_accel_max=0.005485' \
  --vary 'heavy +0.3 N:hull.heaviness_n=0.3' \
  --vary 'light -0.3 N:hull.heaviness_n=-0.3' \
  --vary 'cross-flow 1.0:drag.crossflow_cd=1.0' \
  --vary 'axial 0.08:drag.axial_cd=0.08' \
  --vary 'air data:air_data.bias_mps=0.1;air_data.noise_mps=0.05;air_data.noise_time_s=2' \
  --vary 'free-stream gusts:turbulence.intensity=free_stream' \
  --vary 'ISA lapse:air.lapse=isa' \
  --vary 'realistic:vehicle=realistic'
