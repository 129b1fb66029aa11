//! BVH build time and single-thread closest-hit / shadow-ray throughput on generated scenes of
//! 1000 UV spheres (~0.96 M triangles) with incoherent rays: random origins inside the scene's
//! bounds, uniformly random directions. Two layouts: `scattered` (random centres in a 100³ box,
//! radii 1–4: sparse, long rays, ~1/3 of the rays escape) and `grid` (10×10×10 spheres of radius 1
//! spaced 2.5 apart: dense, short rays). Criterion reports the throughput in elements (rays) per
//! second; the hit fraction of each layout is printed once.
//!
//! `diffuse_*` is the path tracer's workload and the one the research probe measured (cosine rays
//! leaving a surface): the origins are the closest hits of the random rays, offset along the
//! geometric normal to the side the ray came from, with cosine-distributed directions about that
//! normal. Random rays from empty space are harder than that: they start far from any surface,
//! cross many overlapping sphere boxes, and in `scattered` a third of them traverse the whole
//! scene without hitting anything. Ray generation is never timed (the rays are made up front).
//!
//! Criterion times wall clock, which on a shared, loaded machine counts time the thread spent
//! waiting for a core. So each layout also prints per-thread figures from CPU time actually run
//! (`/proc/self/task/*/schedstat`, ns resolution; Linux only, skipped elsewhere): those are the
//! numbers to compare with other machines' single-thread figures.
//!
//! Run: `cargo bench -p tracer --bench accel` (`-- --test` for a quick smoke run).

use btf::Frame;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use std::hint::black_box;
use tracer::accel::{Accel, Kernel};
use tracer::sampler::Sampler;
use tracer::sampling::{cosine_hemisphere, uniform_sphere};

const SPHERES: u32 = 1000;
const SEGMENTS: u32 = 32;
const RINGS: u32 = 16;
const RAYS: usize = 200_000;
const EXTENT: f32 = 50.0;

/// Sphere centres and radii of a layout, and the half-extent of its bounds.
fn layout(grid: bool) -> (Vec<(Vec3, f32)>, f32) {
    if grid {
        let n = 10;
        let spacing = 2.5;
        let half = (n as f32 - 1.0) * spacing / 2.0;
        let centres = (0..n * n * n)
            .map(|i| {
                let (x, y, z) = (i % n, (i / n) % n, i / (n * n));
                (
                    Vec3::new(x as f32, y as f32, z as f32) * spacing - Vec3::splat(half),
                    1.0,
                )
            })
            .collect();
        (centres, half + 1.0)
    } else {
        let mut s = Sampler::new(2024, 0, 0);
        let centres = (0..SPHERES)
            .map(|_| {
                let c = (Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - Vec3::ONE)
                    * EXTENT;
                (c, 1.0 + 3.0 * s.next_f32())
            })
            .collect();
        (centres, EXTENT)
    }
}

fn spheres(centres: &[(Vec3, f32)]) -> Vec<[Vec3; 3]> {
    let mut tris = Vec::new();
    for &(c, r) in centres {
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

fn rays(extent: f32) -> Vec<(Vec3, Vec3)> {
    let mut s = Sampler::new(7, 0, 0);
    (0..RAYS)
        .map(|_| {
            let o =
                (Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - Vec3::ONE) * extent;
            (o, uniform_sphere(s.next_2d()))
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    if !std::env::args().any(|a| a == "--test") {
        calibration();
    }
    for grid in [false, true] {
        bench_layout(c, grid);
    }
}

fn bench_layout(c: &mut Criterion, grid: bool) {
    let (centres, extent) = layout(grid);
    let tris = spheres(&centres);
    let rays = rays(extent);
    let name = if grid { "grid" } else { "scattered" };
    // Single-threaded build, to compare per-thread figures (obvhs builds in parallel otherwise).
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut g = c.benchmark_group(format!("accel/{name}_{}k_tris", tris.len() / 1000));
    g.sample_size(10);
    g.throughput(Throughput::Elements(tris.len() as u64));
    g.bench_function("build_1_thread", |b| {
        b.iter(|| one_thread.install(|| black_box(Accel::build(&tris))))
    });
    g.bench_function("build_all_threads", |b| {
        b.iter(|| black_box(Accel::build(&tris)))
    });
    let accel = Accel::build(&tris);
    let hits = rays
        .iter()
        .filter(|&&(o, d)| accel.closest(o, d, 0.0, f32::INFINITY).is_some())
        .count();
    println!(
        "{name}: {} triangles, {:.1} % of the rays hit",
        tris.len(),
        100.0 * hits as f64 / rays.len() as f64
    );
    let diffuse = diffuse_rays(&accel, &tris, &rays);
    // `-- --test` is a smoke run: skip the extra timed passes.
    if !std::env::args().any(|a| a == "--test") {
        cpu_report(name, &tris, &one_thread, &rays, &diffuse);
    }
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
    g.throughput(Throughput::Elements(diffuse.len() as u64));
    g.bench_function("diffuse_closest_hit_1_thread", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for &(o, d) in &diffuse {
                hits += accel.closest(o, d, 0.0, f32::INFINITY).is_some() as u32;
            }
            black_box(hits)
        })
    });
    g.bench_function("diffuse_shadow_1_thread", |b| {
        b.iter(|| {
            let mut blocked = 0u32;
            for &(o, d) in &diffuse {
                blocked += accel.occluded(o, d, 0.0, f32::INFINITY) as u32;
            }
            black_box(blocked)
        })
    });
    g.finish();
}

/// The research probe's workload (rust-anchors.md §1.6: obvhs's 512² demo terrain, 524 k
/// triangles, cosine rays leaving the surface upwards), timed the same way, so that figures from
/// this run can be compared with the probe's on the machine's current state.
fn calibration() {
    let tris: Vec<[Vec3; 3]> = obvhs::test_util::geometry::demoscene(512, 0)
        .iter()
        .map(|t| [t.v0.into(), t.v1.into(), t.v2.into()])
        .collect();
    let accel = Accel::build(&tris);
    let mut s = Sampler::new(5, 0, 0);
    let rays: Vec<(Vec3, Vec3)> = (0..RAYS)
        .filter_map(|_| {
            let t = tris[((s.next_f32() * tris.len() as f32) as usize).min(tris.len() - 1)];
            let n = (t[1] - t[0]).cross(t[2] - t[0]).try_normalize()?;
            let n = if n.y < 0.0 { -n } else { n };
            let b = tracer::sampling::uniform_triangle(s.next_2d());
            let p = t[0] * (1.0 - b.x - b.y) + t[1] * b.x + t[2] * b.y + n * 1e-4;
            Some((
                p,
                Frame::from_normal(n).to_world(cosine_hemisphere(s.next_2d())),
            ))
        })
        .collect();
    let mut hits = 0;
    let Some(sec) = cpu_seconds(|| {
        hits = rays
            .iter()
            .filter(|&&(o, d)| accel.closest(o, d, 0.0, f32::INFINITY).is_some())
            .count();
    }) else {
        return;
    };
    println!(
        "probe terrain ({} triangles, CPU time, 1 thread): diffuse closest {:.2} Mrays/s, {:.1} % hit",
        tris.len(),
        rays.len() as f64 / sec * 1e-6,
        100.0 * hits as f64 / rays.len() as f64
    );
}

/// CPU time run so far by all of this process's threads, in ns (None off Linux).
fn cpu_ns() -> Option<u64> {
    let mut total = 0;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        total += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total)
}

/// CPU seconds taken by `f` (best of three, to drop one-off page faults and cold caches).
fn cpu_seconds(mut f: impl FnMut()) -> Option<f64> {
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t0 = cpu_ns()?;
        f();
        best = best.min((cpu_ns()? - t0) as f64 * 1e-9);
    }
    Some(best)
}

/// Prints build CPU time and per-thread Mrays/s measured in CPU time, for each traversal kernel
/// (`accel::Kernel`; the same hits, different code) in this one run, with each kernel's speed
/// relative to the first (obvhs' baseline build).
fn cpu_report(
    name: &str,
    tris: &[[Vec3; 3]],
    one_thread: &rayon::ThreadPool,
    rays: &[(Vec3, Vec3)],
    diffuse: &[(Vec3, Vec3)],
) {
    let Some(build) = cpu_seconds(|| {
        one_thread.install(|| black_box(Accel::build(tris)));
    }) else {
        return;
    };
    println!("{name} (CPU time, 1 thread): build {build:.2} s");
    let mrays = |accel: &Accel, rays: &[(Vec3, Vec3)], shadow: bool| {
        let s = cpu_seconds(|| {
            let mut n = 0u32;
            for &(o, d) in rays {
                n += if shadow {
                    accel.occluded(o, d, 0.0, f32::INFINITY)
                } else {
                    accel.closest(o, d, 0.0, f32::INFINITY).is_some()
                } as u32;
            }
            black_box(n);
        })
        .unwrap_or(f64::NAN);
        rays.len() as f64 / s * 1e-6
    };
    let mut accel = Accel::build(tris);
    let mut first: Option<[f64; 4]> = None;
    for kernel in [
        Kernel::Baseline,
        Kernel::ObvhsV3,
        Kernel::Wide8V3,
        Kernel::Wide8LeafV3,
    ] {
        accel.set_kernel(kernel);
        if accel.kernel() != kernel {
            continue;
        }
        let f = [
            mrays(&accel, rays, false),
            mrays(&accel, rays, true),
            mrays(&accel, diffuse, false),
            mrays(&accel, diffuse, true),
        ];
        let base = *first.get_or_insert(f);
        let r = |i: usize| f[i] / base[i];
        println!(
            "  {kernel:?}: random rays: closest {:.2} ({:.2}×), shadow {:.2} ({:.2}×) Mrays/s; \
             diffuse rays ({} of them): closest {:.2} ({:.2}×), shadow {:.2} ({:.2}×) Mrays/s",
            f[0],
            r(0),
            f[1],
            r(1),
            diffuse.len(),
            f[2],
            r(2),
            f[3],
            r(3),
        );
    }
}

/// Cosine-distributed rays leaving the surface at the closest hits of `rays`.
fn diffuse_rays(accel: &Accel, tris: &[[Vec3; 3]], rays: &[(Vec3, Vec3)]) -> Vec<(Vec3, Vec3)> {
    let mut s = Sampler::new(9, 0, 0);
    rays.iter()
        .filter_map(|&(o, d)| {
            let h = accel.closest(o, d, 0.0, f32::INFINITY)?;
            let t = tris[h.triangle as usize];
            let n = (t[1] - t[0]).cross(t[2] - t[0]).try_normalize()?;
            let n = if n.dot(d) > 0.0 { -n } else { n };
            let p = o + d * h.t + n * 1e-4;
            Some((
                p,
                Frame::from_normal(n).to_world(cosine_hemisphere(s.next_2d())),
            ))
        })
        .collect()
}

criterion_group!(benches, bench);
criterion_main!(benches);
