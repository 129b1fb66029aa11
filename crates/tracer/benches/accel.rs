//! BVH build time and single-thread closest-hit / shadow-ray throughput on a generated scene of
//! 1000 UV spheres (~0.96 M triangles) with incoherent rays: random origins inside the scene's
//! bounds, uniformly random directions. Criterion reports the throughput in elements (rays) per
//! second.
//!
//! Run: `cargo bench -p tracer --bench accel` (`-- --test` for a quick smoke run).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use std::hint::black_box;
use tracer::accel::Accel;
use tracer::sampler::Sampler;
use tracer::sampling::uniform_sphere;

const SPHERES: u32 = 1000;
const SEGMENTS: u32 = 32;
const RINGS: u32 = 16;
const RAYS: usize = 200_000;
const EXTENT: f32 = 50.0;

fn spheres() -> Vec<[Vec3; 3]> {
    let mut s = Sampler::new(2024, 0, 0);
    let mut tris = Vec::new();
    for _ in 0..SPHERES {
        let c = (Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - Vec3::ONE) * EXTENT;
        let r = 1.0 + 3.0 * s.next_f32();
        let p = |ring: u32, seg: u32| {
            let theta = std::f32::consts::PI * ring as f32 / RINGS as f32;
            let phi = 2.0 * std::f32::consts::PI * seg as f32 / SEGMENTS as f32;
            c + r * Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            )
        };
        for ring in 0..RINGS {
            for seg in 0..SEGMENTS {
                let (a, b, cc, d) = (
                    p(ring, seg),
                    p(ring + 1, seg),
                    p(ring + 1, seg + 1),
                    p(ring, seg + 1),
                );
                if ring != 0 {
                    tris.push([a, b, d]);
                }
                if ring != RINGS - 1 {
                    tris.push([d, b, cc]);
                }
            }
        }
    }
    tris
}

fn rays() -> Vec<(Vec3, Vec3)> {
    let mut s = Sampler::new(7, 0, 0);
    (0..RAYS)
        .map(|_| {
            let o =
                (Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - Vec3::ONE) * EXTENT;
            (o, uniform_sphere(s.next_2d()))
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let tris = spheres();
    let rays = rays();
    // Single-threaded build, to compare per-thread figures (obvhs builds in parallel otherwise).
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut g = c.benchmark_group(format!("accel/{}k_tris", tris.len() / 1000));
    g.sample_size(10);
    g.throughput(Throughput::Elements(tris.len() as u64));
    g.bench_function("build_1_thread", |b| {
        b.iter(|| one_thread.install(|| black_box(Accel::build(&tris))))
    });
    g.bench_function("build_all_threads", |b| {
        b.iter(|| black_box(Accel::build(&tris)))
    });
    let accel = Accel::build(&tris);
    g.throughput(Throughput::Elements(rays.len() as u64));
    g.bench_function("closest_hit_1_thread", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for &(o, d) in &rays {
                hits += accel.closest(o, d, 0.0, f32::INFINITY).is_some() as u32;
            }
            black_box(hits)
        })
    });
    g.bench_function("shadow_1_thread", |b| {
        b.iter(|| {
            let mut blocked = 0u32;
            for &(o, d) in &rays {
                blocked += accel.occluded(o, d, 0.0, f32::INFINITY) as u32;
            }
            black_box(blocked)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
