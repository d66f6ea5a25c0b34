#!/usr/bin/env bash
# The one test command (README "Run all tests"). Set-up-free: it installs or builds everything
# the tests need (the Python venv with pymavlink and leeway-gcs for the ground-station tests,
# the Rust build), then checks formatting and lints and runs every test in the workspace, then
# the ground-station tool's tests, the Ray campaign test and the GDAL cross-check of the raster
# readers (pytest; any
# failure, or no test collected, fails the run).
set -euo pipefail
cd "$(dirname "$0")/.."

# Each step says how long the run has taken so far (bash's SECONDS), so the slow steps show.
step() { printf '\n==> [%dm%02ds] %s\n' $((SECONDS / 60)) $((SECONDS % 60)) "$*"; }

step "Python venv with pymavlink and leeway-gcs (tests/pyenv.sh)"
bash tests/pyenv.sh
export LEEWAY_PYTHON="$PWD/.venv/bin/python"

step "documentation links (scripts/check-links.py: every relative link and anchor resolves)"
python3 scripts/check-links.py

step "the house's debt (scripts/house.py --check: no new file circle, no new function over 80 lines)"
python3 scripts/house.py --check

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy --all-targets -- -D warnings"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "cargo test (workspace)"
cargo test --workspace --locked -- --skip interop_ardupilot

step "interop with ArduPilot's Blimp SITL (tests/interop_ardupilot.rs: ~20-25 s; says SKIPPED without the binary)"
cargo test --locked --test interop_ardupilot -- --nocapture

step "leeway-gcs (pytest tests/gcs, against target/debug/leeway and leeway-sitl)"
# A dev build: `cargo test`'s binaries were built with the dev-dependencies' features, so
# neither profile reuses them; the unoptimised build of the two workspace crates is the
# quicker (about 30 s here, against 2 min for the test profile's).
cargo build --workspace --locked --bins
"$LEEWAY_PYTHON" -m pytest -q -p no:cacheprovider tests/gcs

step "leeway-eval-ray on a local two-worker Ray cluster, one worker killed (pytest tests/campaign, ~30-60 s)"
"$LEEWAY_PYTHON" -m pytest -q -p no:cacheprovider tests/campaign

step "GDAL cross-check of the raster readers (pytest tests/dem, rasterio and pyproj against target/debug/leeway)"
"$LEEWAY_PYTHON" -m pytest -q -p no:cacheprovider tests/dem

step "done"
