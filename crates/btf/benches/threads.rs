//! (c) One versus two threads: throughput of warm-cache evaluation on a rayon pool of 1 and of 2 threads
//! (target ≥ 1.7×), for the coherent sweep trace and for random directions.

mod common;
use btf::Btf;
use common::*;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;
use std::time::Instant;

fn replay(b: &Btf, trace: &[Query]) {
    trace.par_chunks(512).for_each(|ch| {
        for q in ch {
            std::hint::black_box(b.eval(q.x, q.y, q.wi, q.wo).unwrap());
        }
    });
}

fn bench(c: &mut Criterion) {
    let b = open(1.0);
    let size = b.width() as f32;
    let traces = [
        (
            "sweep",
            sweep_trace(
                if quick() { 1 } else { 4 },
                if quick() { 32 } else { 128 },
                size,
            ),
        ),
        (
            "random",
            random_trace(if quick() { 2000 } else { 65_536 }, size, 3),
        ),
    ];
    for (_, t) in &traces {
        replay(&b, t);
    }
    let pools: Vec<(usize, rayon::ThreadPool)> = [1, 2]
        .iter()
        .map(|&n| {
            (
                n,
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .unwrap(),
            )
        })
        .collect();
    println!("\nwarm-cache throughput, 1 vs 2 threads (best of 5 replays):");
    for (name, t) in &traces {
        let mut rate = [0.0f64; 2];
        for (k, (_, pool)) in pools.iter().enumerate() {
            for _ in 0..5 {
                let s = Instant::now();
                pool.install(|| replay(&b, t));
                rate[k] = rate[k].max(t.len() as f64 / s.elapsed().as_secs_f64());
            }
        }
        println!(
            "{name:<7} 1 thread {:>12.0} evals/s, 2 threads {:>12.0} evals/s, ratio {:.2}×",
            rate[0],
            rate[1],
            rate[1] / rate[0]
        );
    }
    let mut g = c.benchmark_group("threads");
    g.sample_size(10)
        .measurement_time(std::time::Duration::from_secs(3));
    for (name, t) in &traces {
        g.throughput(Throughput::Elements(t.len() as u64));
        for (n, pool) in &pools {
            g.bench_with_input(BenchmarkId::new(*name, n), t, |bn, t| {
                bn.iter(|| pool.install(|| replay(&b, t)))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
