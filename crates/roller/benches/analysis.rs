//! Analysis time on a Bonn-sized synthetic dataset: 256² slices, of which the analysis reads a
//! spread subset of 100 (as the caller would pick from 81×81), 16 PCA components, 2 tiles.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use roller::{AnalysisParams, FeatureImage, analyze};

mod common;

fn bench_analysis(c: &mut Criterion) {
    let size = 256;
    let slices = common::woven_slices(size, 100);
    let features = FeatureImage::from_slices(size, size, &slices, 16).expect("valid slices");
    let params = AnalysisParams::default();
    let mut group = c.benchmark_group("analysis_256");
    group.sample_size(10);
    group.bench_function("features_100_slices_16_components", |b| {
        b.iter(|| FeatureImage::from_slices(size, size, black_box(&slices), 16).expect("valid"))
    });
    group.bench_function("analyze_2_tiles", |b| {
        b.iter(|| analyze(black_box(&features), &params).expect("analysis"))
    });
    group.bench_function("features_and_analyze_2_tiles", |b| {
        b.iter(|| {
            let f = FeatureImage::from_slices(size, size, black_box(&slices), 16).expect("valid");
            analyze(&f, &params).expect("analysis")
        })
    });
    group.finish();
    let set = analyze(&features, &params).expect("analysis");
    let r = set.report();
    eprintln!(
        "analysis report: tile {} (range {:?}, {} sizes tried), q {:.3}, corner seams {:.3}, period {:?}, timing {:?}",
        r.tile_size,
        r.size_range,
        r.sizes_tried,
        r.seam_cost,
        r.corner_seam_cost,
        r.period,
        r.timing
    );
}

criterion_group!(benches, bench_analysis);
criterion_main!(benches);
