#!/usr/bin/env bash
# Runs every coverage-guided fuzz target (fuzz/, cargo-fuzz on nightly) for SECONDS each
# (default 30), one at a time (one libFuzzer process, no -jobs/-fork), at low priority, starting from the committed corpus. New
# corpus entries go to fuzz/target/corpus-new/TARGET (not committed: scripts/fuzz-cmin.sh
# minimises them with the committed corpus into fuzz/corpus/). A crash stops the run; libFuzzer
# writes the input to fuzz/artifacts/TARGET/. The committed corpora are replayed on stable
# by `cargo test --test fuzz_corpora` (part of scripts/test.sh); this script is not. A target
# with a dictionary, fuzz/dict/TARGET.dict (a format's keys, names and values), is given it.
# scripts/fuzz-pcs.py names the code a run's new corpus entries reach.
#   scripts/fuzz.sh [SECONDS] [TARGET...]
# Needs: rustup's nightly toolchain and `cargo +nightly install cargo-fuzz --locked`.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"

secs="${1:-30}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    mapfile -t targets < <(cargo +nightly fuzz list)
fi

for t in "${targets[@]}"; do
    printf '\n==> fuzz %s for %s s\n' "$t" "$secs"
    mkdir -p "target/corpus-new/$t"
    dict=()
    if [ -f "dict/$t.dict" ]; then
        dict=("-dict=dict/$t.dict")
    fi
    # No sanitizer (safe Rust: ASan only halves the speed), but debug assertions on, so an
    # arithmetic overflow panics as it does under `cargo test`.
    nice -n 19 cargo +nightly fuzz run --sanitizer none --debug-assertions "$t" \
        "target/corpus-new/$t" "corpus/$t" -- \
        -max_total_time="$secs" -rss_limit_mb=2048 -max_len=65536 -timeout=10 \
        -print_final_stats=1 "${dict[@]}"
done
