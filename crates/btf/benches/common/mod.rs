//! Shared bench fixtures: a dataset from the virtual gonioreflectometer (cached under the target dir) and lookup traces.
#![allow(dead_code)]

use btf::{
    AzimuthConvention, Btf, BtfOptions, DirectionSpec, FileKind, GonioOptions, ProceduralMaterial,
    Spherical,
};
use glam::Vec3;
use std::path::PathBuf;

/// `cargo bench -- --test` runs each bench once: use a tiny dataset then.
pub fn quick() -> bool {
    std::env::args().any(|a| a == "--test")
}

/// One BTF query: source texel coordinates and local directions.
#[derive(Clone, Copy, Debug)]
pub struct Query {
    pub x: f32,
    pub y: f32,
    pub wi: Vec3,
    pub wo: Vec3,
}

/// The bench dataset: Bonn 81 × 81 directions, 64×64 texel JPEG fabric (6561 slices, 12 KiB decoded each),
/// or a 16×16 coarse one under `--test`. Synthesised once and kept in the target dir.
pub fn dataset() -> PathBuf {
    let (name, opts) = if quick() {
        let o = GonioOptions {
            material: ProceduralMaterial::Fabric,
            size: 16,
            lights: DirectionSpec::coarse(),
            views: DirectionSpec::coarse(),
            format: FileKind::Jpeg,
            exposure: 2.0,
            ..Default::default()
        };
        ("btf-bench-fabric16-coarse", o)
    } else {
        let o = GonioOptions {
            material: ProceduralMaterial::Fabric,
            size: 64,
            format: FileKind::Jpeg,
            exposure: 2.0,
            ..Default::default()
        };
        ("btf-bench-fabric64-bonn", o)
    };
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    if !dir.join("btf.json").is_file() {
        let r = btf::measure(&dir, &opts).expect("measure bench dataset");
        eprintln!("{r}");
    }
    dir
}

pub fn open(budget_fraction: f64) -> Btf {
    let dir = dataset();
    let src = btf::open(&dir).expect("open bench dataset");
    let total = src.slice_bytes() * src.slice_count();
    let budget = ((total as f64 * budget_fraction) as usize).max(9 * src.slice_bytes());
    Btf::open(
        &dir,
        BtfOptions {
            cache_budget: budget,
            ..Default::default()
        },
    )
    .expect("open")
}

struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn hemi(&mut self) -> Vec3 {
        // Cosine-weighted, as a path tracer's directions roughly are.
        let (a, b) = (self.f(), self.f());
        let r = a.sqrt();
        let p = b * std::f32::consts::TAU;
        Vec3::new(r * p.cos(), r * p.sin(), (1.0 - a).max(1e-4).sqrt())
    }
}

/// Independent random directions and texels.
pub fn random_trace(n: usize, size: f32, seed: u64) -> Vec<Query> {
    let mut r = Rng(seed | 1);
    (0..n)
        .map(|_| Query {
            x: r.f() * size,
            y: r.f() * size,
            wi: r.hemi(),
            wo: r.hemi(),
        })
        .collect()
}

/// A plausible render trace: a camera sweeping over a textured plane (UV repeated 8×) under a point light,
/// pixels in scanline order within 16×16 tiles, several frames as the camera orbits. Directions change
/// slowly from pixel to pixel, as primary hits of a path tracer do.
pub fn sweep_trace(frames: usize, res: usize, size: f32) -> Vec<Query> {
    let mut out = Vec::with_capacity(frames * res * res);
    let light = Vec3::new(0.4, -0.3, 1.2);
    for f in 0..frames {
        let a = f as f32 / frames as f32 * std::f32::consts::TAU;
        let cam = Vec3::new(1.4 * a.cos(), 1.4 * a.sin(), 1.0);
        let fwd = (-cam).normalize();
        let right = fwd.cross(Vec3::Z).normalize();
        let up = right.cross(fwd);
        for ty in (0..res).step_by(16) {
            for tx in (0..res).step_by(16) {
                for py in ty..(ty + 16).min(res) {
                    for px in tx..(tx + 16).min(res) {
                        let sx = (px as f32 + 0.5) / res as f32 * 2.0 - 1.0;
                        let sy = 1.0 - (py as f32 + 0.5) / res as f32 * 2.0;
                        let d = (fwd + right * sx * 0.6 + up * sy * 0.6).normalize();
                        if d.z >= -1e-4 {
                            continue;
                        }
                        let t = -cam.z / d.z;
                        let p = cam + d * t;
                        if p.x.abs() > 1.0 || p.y.abs() > 1.0 {
                            continue;
                        }
                        // Plane frame: t_u = +x, t_v = −y (v grows down the image), n = +z: a mirrored frame.
                        let to_local = |w: Vec3| Vec3::new(w.x, -w.y, w.z);
                        let (u, v) = ((p.x + 1.0) * 4.0, (1.0 - p.y) * 4.0);
                        out.push(Query {
                            x: u * size,
                            y: v * size,
                            wi: to_local((light - p).normalize()),
                            wo: to_local((cam - p).normalize()),
                        });
                    }
                }
            }
        }
    }
    out
}

/// Angles of a measured pair as local directions, for sanity output.
pub fn local(theta: f32, phi: f32) -> Vec3 {
    AzimuthConvention::BONN.from_dataset(Spherical::from_degrees(theta, phi).to_local())
}

/// CPU time of the calling thread in nanoseconds (Linux `/proc/thread-self/schedstat`), so that per-call
/// figures do not count time the thread spent descheduled on a loaded machine. `None` elsewhere.
pub fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Runs `f` `n` times and returns (wall ns per call, thread-CPU ns per call).
pub fn per_call(n: usize, mut f: impl FnMut(usize)) -> (f64, Option<f64>) {
    let c0 = thread_cpu_ns();
    let t0 = std::time::Instant::now();
    for i in 0..n {
        f(i);
    }
    let wall = t0.elapsed().as_nanos() as f64 / n as f64;
    let cpu = match (c0, thread_cpu_ns()) {
        (Some(a), Some(b)) => Some((b - a) as f64 / n as f64),
        _ => None,
    };
    (wall, cpu)
}
