//! Factored evaluation (issue 11): ns per call on one thread, warm, K = 16, linear colour model
//! (target ≤ 50 ns), against the raw 9-slice evaluation of the `eval` bench's dataset measured
//! in the same run. Two factored files, built in memory by the tests' byte-level builder: the
//! raw dataset's geometry (Bonn 81 × 81 directions, 64² texels) and UBO2014's (151 × 151
//! directions, 400² texels, 34 MiB of factors, so random texels miss the CPU caches).

#[path = "../tests/common/bonn.rs"]
mod bonn;
mod common;

use btf::{Btf, BtfOptions, Ubo2014File};
use common::*;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

/// Bonn UBO2014 dome 1 (btflib `create_ubo_dome1_sampling.m`), radians, φ in [−180°, 180°).
fn dome1() -> Vec<(f32, f32)> {
    let theta = [0.0f32, 11.0, 23.5, 30.0, 37.5, 45.0, 52.5, 60.0, 67.5, 75.0];
    let count = [1, 6, 12, 12, 12, 18, 18, 24, 24, 24];
    let offset = [0.0f32, 15.0, 0.0, 15.0, 0.0, 0.0, 7.5, 0.0, 7.5, 0.0];
    let mut d = Vec::new();
    for r in 0..theta.len() {
        for i in 0..count[r] {
            let mut phi = 360.0 * i as f32 / count[r] as f32 + offset[r];
            if phi >= 180.0 {
                phi -= 360.0;
            }
            d.push((theta[r].to_radians(), phi.to_radians()));
        }
    }
    d
}

fn factored(dirs: Vec<(f32, f32)>, size: u32, k: usize, model: i32) -> Btf {
    let spec = bonn::Spec {
        lights: dirs.clone(),
        views: dirs,
        width: size,
        height: size,
        scalar: 2,
        model,
        k: [k; 3],
        ..bonn::Spec::default()
    };
    let bytes = bonn::build(&spec).bytes;
    let f = Ubo2014File::from_bytes(&bytes, Path::new("bench.btf")).expect("bench file");
    Btf::from_factored(Arc::new(f), BtfOptions::default())
}

/// One query's (light, view, weight) triples, how many of them count, and its bilinear taps.
type Prepared = (
    btf::evaluator::SliceWeights9,
    usize,
    ([(u32, u32); 4], [f32; 4]),
);

/// The trace's direction weights and bilinear taps worked out beforehand, as the tracer has them
/// when it evaluates: what is left to time is the material's data access alone.
fn prepared(b: &Btf, trace: &[Query]) -> Vec<Prepared> {
    trace
        .iter()
        .map(|q| {
            let (pairs, k) = b.weights(q.wi, q.wo).unwrap_or(([(0, 0, 0.0); 9], 0));
            let taps = btf::evaluator::bilinear_taps(q.x, q.y, b.width(), b.height());
            (pairs, k, taps)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let raw = open(1.0);
    let bonn81: Vec<(f32, f32)> = raw
        .source()
        .lights()
        .angles_deg()
        .iter()
        .map(|&(t, p)| (t.to_radians(), p.to_radians()))
        .collect();
    let (big_dirs, big_size) = if quick() {
        (bonn81.clone(), 32)
    } else {
        (dome1(), 400)
    };
    let small = factored(bonn81, raw.width(), 16, 0);
    let big = factored(big_dirs, big_size, 16, 0);
    let big_log = factored(dome1_or_small(), if quick() { 16 } else { 400 }, 16, 11);
    let n = if quick() { 1000 } else { 2_000_000 };
    println!(
        "\nfactored vs raw evaluation, warm, one thread (K = 16; factors {} MiB for {}² texels × {} pairs, {} MiB for {}²)",
        small.factors().unwrap().bytes() >> 20,
        small.width(),
        small.source().slice_count(),
        big.factors().unwrap().bytes() >> 20,
        big.width()
    );
    let mut results = Vec::new();
    for (name, b) in [
        ("raw 9 slices (cache warm)", &raw),
        ("factored, same geometry", &small),
        ("factored, UBO2014 geometry", &big),
        ("factored, UBO2014, Ylog (model 11)", &big_log),
    ] {
        let size = b.width() as f32;
        let trace = random_trace(4096, size, 11);
        for q in &trace {
            b.eval(q.x, q.y, q.wi, q.wo).unwrap();
        }
        let (wall, _) = per_call(n, |i| {
            let q = &trace[i % trace.len()];
            black_box(b.eval(q.x, q.y, q.wi, q.wo).unwrap());
        });
        // The material cost alone: weights and taps made beforehand, as the tracer has them.
        let pre = prepared(b, &trace);
        let (taps_wall, _) = per_call(n, |i| {
            let (pairs, k, (t, w)) = &pre[i % pre.len()];
            black_box(b.eval_taps(&pairs[..*k], t, w).unwrap());
        });
        println!(
            "  {name:<36} eval {wall:>6.1} ns/call (weights + data); eval_taps {taps_wall:>6.1} ns/call (data only)"
        );
        results.push((name, wall, taps_wall));
    }
    let (raw_wall, raw_taps) = (results[0].1, results[0].2);
    for (name, wall, taps) in &results[1..] {
        println!(
            "  ratio {name:<30} eval {:.2}× raw, eval_taps {:.2}× raw",
            wall / raw_wall,
            taps / raw_taps
        );
    }
    // The kernel alone, dispatched (AVX2 + FMA where the CPU has them, reading the half rows
    // where F16C is there too) against the same kernels over the same values held as f32 and
    // against the portable loops over the f32 rows (which would widen half rows in software),
    // interleaved in one run.
    println!(
        "\n  factors only (Factors::eval, taps made beforehand), dispatched vs f32 rows vs portable:"
    );
    for (name, b) in [
        ("same geometry", &small),
        ("UBO2014 geometry", &big),
        ("UBO2014, Ylog (model 11)", &big_log),
    ] {
        let f = b.factors().unwrap();
        let g = f.to_f32_sides();
        let size = b.width() as f32;
        let trace = random_trace(4096, size, 17);
        let pre = prepared(b, &trace);
        // The tracer's entry: the light and view weights, not their pairs (straight-line
        // kernel over the 9 slots), against the pairs' loop kernel on the same queries.
        let wts: Vec<_> = trace
            .iter()
            .zip(&pre)
            .map(|(q, (_, _, taps))| {
                let none = [(0, 0.0); 3];
                let l = b.light_weights(q.wi).unwrap_or(none);
                let v = b.view_weights(q.wo).unwrap_or(none);
                (l, v, *taps)
            })
            .collect();
        let (mut fast, mut full, mut port) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut by_weights = f64::INFINITY;
        for _ in 0..3 {
            let (t, _) = per_call(n / 2, |i| {
                let (l, v, (t, w)) = &wts[i % wts.len()];
                black_box(f.eval_weights(l, v, t, w));
            });
            by_weights = by_weights.min(t);
            let (t, _) = per_call(n / 2, |i| {
                let (pairs, k, (t, w)) = &pre[i % pre.len()];
                black_box(f.eval(&pairs[..*k], t, w));
            });
            fast = fast.min(t);
            let (t, _) = per_call(n / 2, |i| {
                let (pairs, k, (t, w)) = &pre[i % pre.len()];
                black_box(g.eval(&pairs[..*k], t, w));
            });
            full = full.min(t);
            let (t, _) = per_call(n / 2, |i| {
                let (pairs, k, (t, w)) = &pre[i % pre.len()];
                black_box(g.eval_portable(&pairs[..*k], t, w));
            });
            port = port.min(t);
        }
        println!(
            "  {name:<28} {} {fast:>6.1} ns/call ({} KiB), f32 rows ({}) {full:>6.1} ns/call ({} KiB): {:.2}× of f32; portable {port:>6.1} ns/call: {:.2}× faster ({:.2}× raw eval_taps)",
            f.kernel_name(),
            f.bytes() >> 10,
            g.kernel_name(),
            g.bytes() >> 10,
            fast / full,
            port / fast,
            fast / raw_taps
        );
        if f.color_model().is_linear() {
            println!(
                "  {:<28} from the light and view weights {by_weights:>6.1} ns/call: {:.2}× of the pairs' kernel",
                "",
                by_weights / fast
            );
        }
    }
    let mut g = c.benchmark_group("factored_warm");
    g.throughput(Throughput::Elements(1));
    for (name, b) in [
        ("raw", &raw),
        ("k16_81x81_64", &small),
        ("k16_ubo2014", &big),
    ] {
        let size = b.width() as f32;
        let trace = random_trace(4096, size, 13);
        let pre = prepared(b, &trace);
        let mut i = 0;
        g.bench_function(format!("eval_taps_{name}"), |bn| {
            bn.iter(|| {
                let (pairs, k, (t, w)) = &pre[i & 4095];
                i += 1;
                black_box(b.eval_taps(&pairs[..*k], t, w).unwrap())
            })
        });
    }
    g.finish();
}

fn dome1_or_small() -> Vec<(f32, f32)> {
    if quick() {
        vec![
            (0.0, 0.0),
            (0.5, 0.0),
            (0.5, 2.0),
            (0.5, -2.0),
            (1.0, 1.0),
            (1.0, -1.0),
            (1.0, 3.0),
        ]
    } else {
        dome1()
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
