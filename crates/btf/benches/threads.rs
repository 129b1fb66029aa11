//! (c) One versus two threads: throughput of warm-cache evaluation on a rayon pool of 1 and of 2 threads
//! (target ≥ 1.7×), for the coherent sweep trace and for random directions, with `eval` (one epoch
//! pin per call) and with one pin per chunk of 512 calls. Besides wall-clock throughput it
//! prints thread-CPU ns per evaluation: if that stays flat from 1 to 2 threads, the cache does not contend
//! and any shortfall in the wall-clock ratio is the machine (other processes holding the cores).

mod common;
use btf::Btf;
use common::*;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Replays the trace; returns summed thread-CPU nanoseconds of the workers.
fn replay(b: &Btf, trace: &[Query], reuse: bool) -> u64 {
    let cpu = AtomicU64::new(0);
    trace.par_chunks(512).for_each(|ch| {
        let c0 = thread_cpu_ns().unwrap_or(0);
        if reuse {
            let guard = btf::pin();
            for q in ch {
                let v = b
                    .prepare(&guard, q.wi, q.wo)
                    .unwrap()
                    .map(|s| s.bilinear(q.x, q.y));
                std::hint::black_box(v);
            }
        } else {
            for q in ch {
                std::hint::black_box(b.eval(q.x, q.y, q.wi, q.wo).unwrap());
            }
        }
        cpu.fetch_add(
            thread_cpu_ns().unwrap_or(0).saturating_sub(c0),
            Ordering::Relaxed,
        );
    });
    cpu.into_inner()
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
        replay(&b, t, false);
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
    println!(
        "\nwarm-cache throughput, 1 vs 2 threads (best of 5 replays; CPU = thread-CPU ns per evaluation):"
    );
    for (name, t) in &traces {
        for reuse in [false, true] {
            let mut rate = [0.0f64; 2];
            let mut cpu = [f64::INFINITY; 2];
            for (k, (_, pool)) in pools.iter().enumerate() {
                for _ in 0..5 {
                    let s = Instant::now();
                    let ns = pool.install(|| replay(&b, t, reuse));
                    rate[k] = rate[k].max(t.len() as f64 / s.elapsed().as_secs_f64());
                    cpu[k] = cpu[k].min(ns as f64 / t.len() as f64);
                }
            }
            println!(
                "{name:<7} {:<16} 1 thread {:>10.0} evals/s ({:>4.0} ns CPU), 2 threads {:>10.0} evals/s ({:>4.0} ns CPU), ratio {:.2}×",
                if reuse { "pin per chunk" } else { "eval" },
                rate[0],
                cpu[0],
                rate[1],
                cpu[1],
                rate[1] / rate[0]
            );
        }
    }
    let mut g = c.benchmark_group("threads");
    g.sample_size(10)
        .measurement_time(std::time::Duration::from_secs(3));
    for (name, t) in &traces {
        g.throughput(Throughput::Elements(t.len() as u64));
        for (n, pool) in &pools {
            g.bench_with_input(BenchmarkId::new(*name, n), t, |bn, t| {
                bn.iter(|| pool.install(|| replay(&b, t, false)))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
