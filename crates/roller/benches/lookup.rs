//! Per-texel lookup time of the synthesis (target < 20 ns).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use roller::{AnalysisParams, FeatureImage, TileSet, analyze};

mod common;

fn bench_lookup(c: &mut Criterion) {
    let size = 128;
    let slices = common::woven_slices(size, 8);
    let features = FeatureImage::from_slices(size, size, &slices, 8).expect("valid slices");
    let tiles = analyze(&features, &AnalysisParams::default()).expect("analysis");
    let identity = TileSet::identity(size as u32, size as u32);
    let n = 4096i64;
    // Pseudo-random coordinates over a wide range, negatives included.
    let coords: Vec<(i64, i64)> = (0..n as u64)
        .map(|k| {
            let h = roller::hash::mix64(k);
            ((h as i32) as i64 >> 8, ((h >> 32) as i32) as i64 >> 8)
        })
        .collect();
    let mut group = c.benchmark_group("lookup");
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("corner_tiles_scanline", |b| {
        b.iter(|| {
            let mut acc = 0u32;
            for x in -n / 2..n / 2 {
                let (sx, sy) = tiles.lookup(black_box(x), black_box(-37));
                acc = acc.wrapping_add(sx ^ sy);
            }
            acc
        })
    });
    group.bench_function("corner_tiles_random", |b| {
        b.iter(|| {
            let mut acc = 0u32;
            for &(x, y) in &coords {
                let (sx, sy) = tiles.lookup(black_box(x), black_box(y));
                acc = acc.wrapping_add(sx ^ sy);
            }
            acc
        })
    });
    group.bench_function("identity_random", |b| {
        b.iter(|| {
            let mut acc = 0u32;
            for &(x, y) in &coords {
                let (sx, sy) = identity.lookup(black_box(x), black_box(y));
                acc = acc.wrapping_add(sx ^ sy);
            }
            acc
        })
    });
    group.finish();
    eprintln!(
        "lookup bench tile set: {} tiles of {}², {} colours",
        tiles.tile_count(),
        tiles.tile_width(),
        tiles.colours()
    );
}

criterion_group!(benches, bench_lookup);
criterion_main!(benches);
