#!/usr/bin/env bash
# The main job on the bundled defaults (README "Run the main job"): builds leeway and the SITL
# in release mode, then runs `leeway demo`, which plans the paper mission (or reuses the cached
# policy), flies it and writes its figures under out/demo/. Extra arguments go to `leeway demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked --workspace --bins
exec target/release/leeway demo "$@"
