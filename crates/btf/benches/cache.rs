//! (b) Cache hit rate and throughput at budgets of 5, 10, 25, 50 and 100 % of the decoded dataset, for
//! random directions and for a coherent camera-sweep trace. Each trace is replayed once from a cold cache
//! (printing hit rate, evaluations per second and decode time), then criterion times warm replays.

mod common;
use btf::Btf;
use common::*;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;
use std::time::Instant;

fn replay(b: &Btf, trace: &[Query]) {
    trace.par_chunks(256).for_each(|ch| {
        for q in ch {
            std::hint::black_box(b.eval(q.x, q.y, q.wi, q.wo).unwrap());
        }
    });
}

fn bench(c: &mut Criterion) {
    let size = open(1.0).width() as f32;
    let n = if quick() { 2000 } else { 20_000 };
    let traces = [
        ("random", random_trace(n, size, 5)),
        (
            "sweep",
            sweep_trace(
                if quick() { 1 } else { 12 },
                if quick() { 32 } else { 128 },
                size,
            ),
        ),
    ];
    let budgets = [0.05, 0.10, 0.25, 0.50, 1.00];
    println!(
        "\ncache hit rates (cold start, {} rayon threads):",
        rayon::current_num_threads()
    );
    println!(
        "{:<8} {:>7} {:>9} {:>9} {:>10} {:>11} {:>10}",
        "trace", "budget", "evals", "hit rate", "misses", "evals/s", "decode s"
    );
    for (name, trace) in &traces {
        for &f in &budgets {
            let b = open(f);
            let t = Instant::now();
            replay(&b, trace);
            let dt = t.elapsed().as_secs_f64();
            let s = b.stats();
            assert!(s.peak_resident_bytes <= s.budget_bytes);
            println!(
                "{:<8} {:>6.0}% {:>9} {:>8.2}% {:>10} {:>11.0} {:>10.2}",
                name,
                f * 100.0,
                trace.len(),
                100.0 * s.hit_rate(),
                s.misses,
                trace.len() as f64 / dt,
                s.decode_time.as_secs_f64()
            );
        }
    }
    let mut g = c.benchmark_group("cache_replay");
    g.sample_size(10)
        .measurement_time(std::time::Duration::from_secs(2));
    for (name, trace) in &traces {
        let chunk = &trace[..trace.len().min(5_000)];
        g.throughput(Throughput::Elements(chunk.len() as u64));
        for &f in &budgets {
            let b = open(f);
            replay(&b, chunk);
            g.bench_with_input(
                BenchmarkId::new(*name, format!("{:.0}%", f * 100.0)),
                &b,
                |bn, b| bn.iter(|| replay(b, chunk)),
            );
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
