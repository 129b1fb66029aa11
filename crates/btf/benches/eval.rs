//! (a) BTF evaluation with a warm cache: ns per `eval` call on one thread (target ≤ 200 ns), and the
//! cost split into direction weights, slice lookup (`prepare`) and bilinear filtering.

mod common;
use common::*;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let b = open(1.0);
    let size = b.width() as f32;
    let trace = random_trace(4096, size, 11);
    let sweep = sweep_trace(1, 128, size);
    for q in trace.iter().chain(&sweep) {
        b.eval(q.x, q.y, q.wi, q.wo).unwrap();
    }
    b.cache().reset_stats();
    let mut g = c.benchmark_group("eval_warm");
    g.throughput(Throughput::Elements(1));
    let mut i = 0;
    g.bench_function("eval_random", |bn| {
        bn.iter(|| {
            let q = &trace[i & 4095];
            i += 1;
            black_box(b.eval(q.x, q.y, q.wi, q.wo).unwrap())
        })
    });
    let mut k = 0;
    g.bench_function("eval_sweep", |bn| {
        bn.iter(|| {
            let q = &sweep[k % sweep.len()];
            k += 1;
            black_box(b.eval(q.x, q.y, q.wi, q.wo).unwrap())
        })
    });
    g.bench_function("weights_only", |bn| {
        bn.iter(|| {
            let q = &trace[i & 4095];
            i += 1;
            black_box(b.weights(q.wi, q.wo))
        })
    });
    g.bench_function("prepare_only", |bn| {
        bn.iter(|| {
            let q = &trace[i & 4095];
            i += 1;
            black_box(b.prepare(q.wi, q.wo).unwrap())
        })
    });
    let sets: Vec<_> = trace
        .iter()
        .take(64)
        .map(|q| b.prepare(q.wi, q.wo).unwrap().unwrap())
        .collect();
    g.bench_function("bilinear_only", |bn| {
        bn.iter(|| {
            let q = &trace[i & 4095];
            i += 1;
            black_box(sets[i & 63].bilinear(q.x, q.y))
        })
    });
    g.finish();
    let s = b.stats();
    println!("warm-cache stats during the eval benches: {s}");
}

criterion_group!(benches, bench);
criterion_main!(benches);
