#!/usr/bin/env bash
# Minimises each target's corpus after scripts/fuzz.sh has grown it: the committed
# fuzz/corpus/TARGET and the run's fuzz/target/corpus-new/TARGET together, through
# `cargo fuzz cmin` with the fuzzing run's flags, written back to fuzz/corpus/TARGET (review
# with `git status fuzz/corpus`, then commit). One libFuzzer process at a time, low priority.
#
# On edges (`-use_counters=0`), not libFuzzer's default features (edges by hit count): after
# the first long run (docs/reliability.md, "Fuzzing and CI") the default kept 20.8 MB of
# corpus, edges keep every edge in 1.4 MB; only the variety of hit counts is lost, which is the
# fuzzer's to regrow, not the repository's to carry.
#   scripts/fuzz-cmin.sh [TARGET...]     (default: every target)
set -euo pipefail
cd "$(dirname "$0")/../fuzz"

targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    mapfile -t targets < <(cargo +nightly fuzz list)
fi

for t in "${targets[@]}"; do
    work="target/cmin/$t"
    rm -rf "$work"
    mkdir -p "$work"
    cp "corpus/$t"/* "$work"/
    if [ -d "target/corpus-new/$t" ]; then
        find "target/corpus-new/$t" -type f -exec cp -t "$work" {} +
    fi
    before=$(find "$work" -type f | wc -l)
    nice -n 19 cargo +nightly fuzz cmin --sanitizer none --debug-assertions "$t" "$work" -- \
        -rss_limit_mb=2048 -max_len=65536 -timeout=10 -use_counters=0
    rm -rf "corpus/$t"
    mv "$work" "corpus/$t"
    printf '==> %s: %s files -> %s files, %s\n' "$t" "$before" \
        "$(find "corpus/$t" -type f | wc -l)" "$(du -sh --apparent-size "corpus/$t" | cut -f1)"
done
