//! Speed of the MAVLink frame layer: what one telemetry datagram costs to encode and parse,
//! with and without MAVLink 2 signing. Target: well under 10 µs per frame, so a 10 Hz
//! telemetry set for two peers is negligible next to the simulation and planning.
//!
//! And the parser's worst cases, in bytes per second: the largest datagram (64 KiB) of 0xFE
//! (every byte a MAVLink 1 start marker), of 0xFD, of crafted false MAVLink 1 starts every
//! third byte whose lengths fit their id (the worst the length filter lets through, each one
//! checksummed), and of random bytes, each with the bounded scan (what the links use) and the
//! exhaustive one (the parser before: 43 ms for the 0xFE datagram). Target: the bounded scan's
//! cost per byte a small constant whatever the bytes (tens of MB/s on a loaded 2-core machine,
//! an order of magnitude or more above the exhaustive scan on 0xFE and the crafted starts).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use leeway::link::frame::{encode, parse_datagram, parse_datagram_with, Resync};
use leeway::link::hostile::worst_cases;
use leeway::link::Signing;
use std::hint::black_box;

#[path = "fixtures/telemetry.rs"]
mod telemetry;
use telemetry::{header, messages};

fn bench(c: &mut Criterion) {
    let msgs = messages();
    c.bench_function("encode 3 frames", |b| {
        b.iter(|| {
            for m in &msgs {
                black_box(encode(header(), black_box(m), None));
            }
        })
    });
    let tx = Signing::new([9u8; 32], 0);
    c.bench_function("encode 3 frames signed", |b| {
        b.iter(|| {
            for m in &msgs {
                black_box(encode(header(), black_box(m), Some(&tx)));
            }
        })
    });
    let datagram: Vec<u8> = msgs
        .iter()
        .flat_map(|m| encode(header(), m, None))
        .collect();
    c.bench_function("parse datagram of 3 frames", |b| {
        b.iter(|| black_box(parse_datagram(black_box(&datagram), None)))
    });
    let junk: Vec<u8> = (0..280u32).map(|i| (i * 37 % 251) as u8).collect();
    c.bench_function("parse 280 bytes of junk", |b| {
        b.iter(|| black_box(parse_datagram(black_box(&junk), None)))
    });
}

fn worst_case(c: &mut Criterion) {
    let mut g = c.benchmark_group("parse 64 KiB hostile");
    for (name, data) in worst_cases(64 * 1024) {
        g.throughput(Throughput::Bytes(data.len() as u64));
        for (scan, resync) in [
            ("bounded", Resync::BOUNDED),
            ("exhaustive", Resync::EXHAUSTIVE),
        ] {
            g.bench_with_input(BenchmarkId::new(scan, name), &data, |b, d| {
                b.iter(|| black_box(parse_datagram_with(black_box(d), None, resync)))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench, worst_case);
criterion_main!(benches);
