//! Speed of the offline inputs to planning: loading a mission (TOML + raster) and the
//! designated wind of paper section IV.
//!
//! `cargo bench --bench designate`

use criterion::{criterion_group, criterion_main, Criterion};
use leeway::mission;
use leeway::terrain::HeightMap;
use leeway::wind::designate_paper;
use std::hint::black_box;
use std::path::Path;

fn shipped(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("mission")
        .join(name)
}

fn bench(c: &mut Criterion) {
    let paper = mission::load(&shipped("paper-hills.toml")).unwrap();
    let ridge = mission::load(&shipped("ridge.toml")).unwrap();
    c.bench_function("load paper-hills.toml", |b| {
        b.iter(|| mission::load(black_box(&shipped("paper-hills.toml"))).unwrap())
    });
    c.bench_function("load ridge.toml (45x45 raster)", |b| {
        b.iter(|| mission::load(black_box(&shipped("ridge.toml"))).unwrap())
    });
    // A DEM in a projected CRS resampled onto the mission's local plane (src/terrain/resample.rs).
    c.bench_function("load maunga-whau.toml (UTM raster resampled)", |b| {
        b.iter(|| mission::load(black_box(&shipped("maunga-whau.toml"))).unwrap())
    });
    c.bench_function("designate terrain:0.4 paper-hills (400 cells)", |b| {
        b.iter(|| designate_paper(black_box(&paper.wind), &paper.grid, &paper.terrain))
    });
    let diagonal = "terrain:0.4:45".parse().unwrap();
    c.bench_function("designate terrain:0.4:45 ridge raster (400 cells)", |b| {
        b.iter(|| designate_paper(black_box(&diagonal), &ridge.grid, &ridge.terrain))
    });
    c.bench_function("raster height, 1000 bilinear lookups", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for k in 0..1000 {
                let t = k as f64 * 0.199;
                s += ridge
                    .terrain
                    .height(black_box(-99.0 + t), black_box(99.0 - t));
            }
            s
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
