#!/usr/bin/env bash
# Flies the whole bad-radio matrix (issue 17 point 2): the paper mission from start II through
# a fault proxy on the vehicle link and another on the ground link (loss, duplicates,
# jitter, reordering, truncation, bit flips, outages), each flight over real UDP on loopback
# against the bundled SITL at 15x, and prints the reliability table of docs/reliability.md
# (markdown) on stdout, with whether each ending was the one its setting expects (and lists
# those that were not); fails if a flight ends in a state the operator cannot read. Every
# setting over UDP, then the vehicle link's settings again with the daemon's `tcpout:` link
# through the TCP proxy (byte loss and corruption inside frames, cuts that close the
# connection). About 20 minutes.
#   scripts/fault-matrix.sh [SUBSTRING]   (only the rows whose "LINK NAME" contains it: "TCP",
#                                          "UDP FC cut", "jitter")
# FAULT_MATRIX_SPEEDUP=K (1-15, default 15) flies at K x real time instead: the radio's times
# stay the vehicle's, the daemon's setpoints stay 10 Hz of wall time, i.e. 10/K Hz of the vehicle's.
# FAULT_MATRIX_TRACE=1 prints each flight's decisions (measured state, scores, predicted cells)
# and the texts the ground station heard.
# The README's test command flies three representative settings, one of them over TCP
# (`cargo test --test daemon bad_radio_`).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -gt 0 ]; then export FAULT_MATRIX_ONLY="$1"; fi
nice -n 10 cargo test --locked --release --test daemon bad_radio_matrix -- \
    --ignored --nocapture --test-threads 1
