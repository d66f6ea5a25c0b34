#!/usr/bin/env bash
# Mismatched winds, fixed vs learning (issue 16, point 3): the paper mission's terrain:0.4
# policy flown from starts I and II in truth winds whose free stream differs from the plan's,
# each (start, truth) once fixed and once learning, on the same seeds.
# Usage: results/replanning/run.sh [SEEDS] [JOBS]   (from the repository root; release build)
set -euo pipefail
SEEDS=${1:-20}
JOBS=${2:-2}
OUT=results/replanning
LEEWAY=${LEEWAY:-target/release/leeway}
truths=()
for s in 0.2 0.4 0.6; do
  for d in -30 0 30; do truths+=("analytic:$s:$d"); done
done
for k in 0.5 1 1.5; do truths+=("field*$k:mission/paper-hills-cfd.vtk"); done
for t in "${truths[@]}"; do
  slug=$(printf %s "$t" | sed 's|mission/paper-hills-cfd.vtk|cfd|; s|[:*]|_|g')
  "$LEEWAY" eval mission/paper-hills.toml --starts I,II --winds terrain:0.4 \
    --truth "$t" --rule expected --learn fixed,learning \
    --seeds "$SEEDS" --jitter 2 --jobs "$JOBS" -o "$OUT/runs/$slug" >/dev/null
done
python3 "$OUT/combine.py" "$OUT/runs" > "$OUT/table.md"
