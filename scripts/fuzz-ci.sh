#!/usr/bin/env bash
# CI's brief fuzzing (issue 17 point 1; `.ci/run` calls it after the test command): every
# target for FUZZ_CI_SECONDS (default 5) from its committed corpus, through scripts/fuzz.sh,
# so a crash, a hang or an out-of-memory the corpora lead to within seconds fails CI. The
# corpora themselves are replayed on stable by the test command (`tests/fuzz_corpora.rs`).
# The targets are those `cargo fuzz list` names (fuzz/Cargo.toml): the parsers, and
# `plan_step`, which takes a mission past its parser through `check`, the resource budget and
# the first sweep of `plan` (what the values imply, not only the syntax).
# Installs cargo-fuzz (pinned) when it is missing. Needs rustup's nightly toolchain: on a
# machine without one it says so and stops, since no other toolchain can be fetched here.
# Costs: cargo-fuzz's install, about 2 minutes; the instrumented build, 7.5 minutes cold on
# this 2-core machine; then seconds per target.
#   scripts/fuzz-ci.sh
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${FUZZ_CI_SECONDS:-5}"

if ! rustup run nightly rustc --version >/dev/null 2>&1; then
    echo "fuzz-ci: no nightly toolchain here: the corpora were replayed (scripts/test.sh), nothing was fuzzed" >&2
    exit 0
fi
if ! cargo +nightly fuzz --version 2>/dev/null | grep -q ' 0\.13\.2'; then
    cargo +nightly install cargo-fuzz --version 0.13.2 --locked
fi
./scripts/fuzz.sh "$secs"
echo "fuzz-ci: every target fuzzed ${secs} s from its corpus; nothing crashed"
