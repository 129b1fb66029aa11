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
    b.cache().unwrap().reset_stats();
    let n = if quick() { 1000 } else { 2_000_000 };
    println!(
        "\nwarm-cache eval, one thread ({} texels, {} slices resident):",
        b.width(),
        b.stats().resident_bytes / b.source().slice_bytes()
    );
    // A working set that stays in the CPU caches: 16 direction pairs, texels within an 8×8 patch.
    let hot: Vec<Query> = trace
        .iter()
        .take(16)
        .enumerate()
        .map(|(i, q)| Query {
            x: 3.0 + (i % 8) as f32 * 0.7,
            y: 5.0 + (i / 8) as f32,
            ..*q
        })
        .collect();
    for (name, t) in [("random", &trace), ("sweep", &sweep), ("hot", &hot)] {
        let (wall, cpu) = per_call(n, |i| {
            let q = &t[i % t.len()];
            black_box(b.eval(q.x, q.y, q.wi, q.wo).unwrap());
        });
        let (ww, wc) = per_call(n, |i| {
            let q = &t[i % t.len()];
            black_box(b.weights(q.wi, q.wo));
        });
        // One guard for many evaluations, as a caller evaluating a batch would hold it.
        let g = btf::pin();
        let (rw, rc) = per_call(n, |i| {
            let q = &t[i % t.len()];
            black_box(
                b.prepare(&g, q.wi, q.wo)
                    .unwrap()
                    .map(|s| s.bilinear(q.x, q.y)),
            );
        });
        drop(g);
        let fmt = |c: Option<f64>| c.map(|c| format!("{c:.0}")).unwrap_or_else(|| "n/a".into());
        println!(
            "  {name:<7} eval {wall:>6.0} ns wall, {:>6} ns thread-CPU; prepare+bilinear under one pin {rw:>6.0} ns wall, {:>6} ns CPU; weights only {ww:>5.0} ns wall, {:>5} ns CPU",
            fmt(cpu),
            fmt(rc),
            fmt(wc)
        );
    }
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
    g.bench_function("eval_sweep_one_pin", |bn| {
        let guard = btf::pin();
        bn.iter(|| {
            let q = &sweep[k % sweep.len()];
            k += 1;
            let v = b
                .prepare(&guard, q.wi, q.wo)
                .unwrap()
                .map(|s| s.bilinear(q.x, q.y));
            black_box(v)
        })
    });
    let mut h = 0;
    g.bench_function("eval_hot", |bn| {
        bn.iter(|| {
            let q = &hot[h & 15];
            h += 1;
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
            let guard = btf::pin();
            black_box(b.prepare(&guard, q.wi, q.wo).unwrap().is_some())
        })
    });
    let guard = btf::pin();
    let sets: Vec<_> = trace
        .iter()
        .take(64)
        .map(|q| b.prepare(&guard, q.wi, q.wo).unwrap().unwrap())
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
