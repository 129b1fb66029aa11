//! A virtual gonioreflectometer: renders a procedural height-field material under every (light, view) pair
//! of a direction set and writes it as a UBO2003 dataset (DESIGN.md §4), in the Bonn orientation
//! (φ = 0 toward the image's left edge, 90° toward its bottom, DESIGN.md §2).
//!
//! The sample is a periodic height field h(x, y) over the slice (x = column, y = row, heights in texel
//! units) with a per-point albedo and a Lambert + GGX specular reflectance. Each slice is rectified onto
//! the reference plane z = 0, as Bonn's are: output texel (x, y) shows the surface point where the
//! orthographic view ray through (x + ½, y + ½, 0) first meets the height field (masking and parallax), lit
//! by a distant light unless the height field blocks the ray toward the light (self-shadowing). The stored
//! value is B = f_r · cos θ_i' · V (with θ_i' measured from the local surface normal): per unit irradiance
//! normal to the light, it includes the cosine, as measured data do (DESIGN.md §3). A flat white Lambertian
//! patch would store cos θ_i / π.

use crate::BtfError;
use crate::convention::AzimuthConvention;
use crate::directions::DirectionSet;
use crate::image_io::{self, FileKind};
use crate::manifest::{FORMAT_VERSION, MANIFEST_NAME, Manifest, ManifestSlice};
use crate::slice::Encoding;
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::{PI, TAU};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The procedural materials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ProceduralMaterial {
    /// Plain-weave fabric: red warp threads along the columns, cream weft threads along the rows.
    #[default]
    Fabric,
    /// Corduroy: rounded vertical ridges (wales) of pile.
    Corduroy,
    /// Varnished wood: grain bands with pore grooves, a sharper highlight.
    Wood,
}

impl std::str::FromStr for ProceduralMaterial {
    type Err = BtfError;
    fn from_str(s: &str) -> Result<Self, BtfError> {
        match s.to_ascii_lowercase().as_str() {
            "fabric" => Ok(ProceduralMaterial::Fabric),
            "corduroy" => Ok(ProceduralMaterial::Corduroy),
            "wood" => Ok(ProceduralMaterial::Wood),
            _ => Err(BtfError::Options(format!(
                "unknown material `{s}`; use fabric, corduroy or wood"
            ))),
        }
    }
}

/// Which directions to measure.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum DirectionSpec {
    /// Bonn UBO2003: rings θ = 0, 15, …, 75° with 1, 6, 12, 18, 20, 24 azimuths (81 directions).
    #[default]
    Bonn,
    /// Rings (θ in integer degrees, number of azimuths from φ = 0 in equal steps, rounded to whole degrees).
    Rings(Vec<(u32, u32)>),
    /// One direction, frontal (θ = 0).
    Frontal,
}

/// The most azimuths one ring may have.
pub const MAX_RING_AZIMUTHS: u32 = 360;

/// The most slices (lights × views) a synthetic dataset may have.
pub const MAX_GONIO_SLICES: u64 = 100_000;

impl DirectionSpec {
    /// A coarse set: θ = 0, 30, 60° with 1, 6, 12 azimuths (19 directions).
    pub fn coarse() -> DirectionSpec {
        DirectionSpec::Rings(vec![(0, 1), (30, 6), (60, 12)])
    }

    /// The direction set.
    pub fn set(&self) -> DirectionSet {
        match self {
            DirectionSpec::Bonn => DirectionSet::bonn(),
            DirectionSpec::Rings(r) => DirectionSet::rings(r),
            DirectionSpec::Frontal => DirectionSet::from_degrees([(0.0, 0.0)]),
        }
    }

    fn check(&self) -> Result<(), BtfError> {
        if let DirectionSpec::Rings(r) = self {
            if r.is_empty() || r.iter().any(|&(t, c)| t >= 90 || c == 0) {
                return Err(BtfError::Options(format!(
                    "direction rings {r:?}: need at least one ring, each with θ < 90° and at least one azimuth"
                )));
            }
            // Azimuths are whole degrees: a ring of more than 360 would repeat directions.
            if let Some(&(t, c)) = r.iter().find(|&&(_, c)| c > MAX_RING_AZIMUTHS) {
                return Err(BtfError::Options(format!(
                    "direction ring {t}:{c}: at most {MAX_RING_AZIMUTHS} azimuths per ring (they are whole degrees)"
                )));
            }
            if r.len() > 90 {
                return Err(BtfError::Options(format!(
                    "{} direction rings: at most 90 (one per whole degree of θ below 90°)",
                    r.len()
                )));
            }
        }
        Ok(())
    }

    /// The number of directions, without building the set.
    pub fn count(&self) -> u64 {
        match self {
            DirectionSpec::Bonn => 81,
            DirectionSpec::Rings(r) => r.iter().map(|&(_, c)| c as u64).sum(),
            DirectionSpec::Frontal => 1,
        }
    }
}

impl std::str::FromStr for DirectionSpec {
    type Err = BtfError;
    /// `bonn`, `coarse`, `frontal`, or rings as `θ:count,θ:count,…` (e.g. `0:1,30:6,60:12`).
    fn from_str(s: &str) -> Result<Self, BtfError> {
        let t = s.trim().to_ascii_lowercase();
        match t.as_str() {
            "bonn" => return Ok(DirectionSpec::Bonn),
            "coarse" => return Ok(DirectionSpec::coarse()),
            "frontal" | "single" => return Ok(DirectionSpec::Frontal),
            _ => {}
        }
        let bad = || {
            BtfError::Options(format!(
                "direction set `{s}`: use bonn, coarse, frontal or rings like `0:1,30:6,60:12` (θ degrees:azimuths)"
            ))
        };
        let rings = t
            .split(',')
            .map(|r| {
                let (a, b) = r.split_once(':').ok_or_else(bad)?;
                Ok((
                    a.trim().parse().map_err(|_| bad())?,
                    b.trim().parse().map_err(|_| bad())?,
                ))
            })
            .collect::<Result<Vec<(u32, u32)>, BtfError>>()?;
        let d = DirectionSpec::Rings(rings);
        d.check()?;
        Ok(d)
    }
}

/// Options of [`measure`].
#[derive(Debug, Clone, PartialEq)]
pub struct GonioOptions {
    /// The material.
    pub material: ProceduralMaterial,
    /// Slice width and height in texels (the sample tiles seamlessly at this period).
    pub size: u32,
    /// Light directions.
    pub lights: DirectionSpec,
    /// View directions.
    pub views: DirectionSpec,
    /// Image format: JPEG (quality 95) or PNG, 8-bit linear; or EXR (float).
    pub format: FileKind,
    /// Seed of the per-thread / per-fibre variation.
    pub seed: u64,
    /// Stored value = exposure · B (8-bit images clip at 1).
    pub exposure: f32,
    /// Also write `btf.json` (float angles, per-slice means, mean colour).
    pub write_manifest: bool,
}

impl Default for GonioOptions {
    fn default() -> Self {
        GonioOptions {
            material: ProceduralMaterial::Fabric,
            size: 256,
            lights: DirectionSpec::Bonn,
            views: DirectionSpec::Bonn,
            format: FileKind::Jpeg,
            seed: 1,
            exposure: 1.0,
            write_manifest: true,
        }
    }
}

/// What [`measure`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct GonioReport {
    /// The dataset folder.
    pub out_dir: PathBuf,
    /// Number of light directions.
    pub lights: usize,
    /// Number of view directions.
    pub views: usize,
    /// Slices written.
    pub slices: usize,
    /// Slice size in texels.
    pub size: u32,
    /// Bytes written.
    pub bytes_written: u64,
    /// Wall time.
    pub elapsed: Duration,
}

impl std::fmt::Display for GonioReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "wrote {} slices ({} lights × {} views, {}×{} texels, {:.1} MiB) to {} in {:.1} s",
            self.slices,
            self.lights,
            self.views,
            self.size,
            self.size,
            self.bytes_written as f64 / 1048576.0,
            self.out_dir.display(),
            self.elapsed.as_secs_f64()
        )
    }
}

/// Reflectance parameters of a material.
#[derive(Debug, Clone, Copy)]
struct Gloss {
    /// Weight of the specular lobe.
    ks: f32,
    /// GGX roughness α.
    alpha: f32,
}

fn hash(mut x: u64) -> u64 {
    x ^= x >> 33;
    x = x.wrapping_mul(0xff51afd7ed558ccd);
    x ^= x >> 33;
    x = x.wrapping_mul(0xc4ceb9fe1a85ec53);
    x ^ (x >> 33)
}

fn rand01(seed: u64, a: i64, b: i64) -> f32 {
    (hash(seed ^ hash((a as u64).wrapping_mul(0x9E3779B97F4A7C15) ^ (b as u64))) >> 40) as f32
        / (1u64 << 24) as f32
}

/// The procedural sample: height and albedo at any point, periodic with period `size`.
#[derive(Debug, Clone)]
pub(crate) struct Sample {
    material: ProceduralMaterial,
    size: f32,
    seed: u64,
    /// Thread / ridge period in texels.
    period: f32,
}

impl Sample {
    pub(crate) fn new(material: ProceduralMaterial, size: u32, seed: u64) -> Sample {
        let s = size as f32;
        let count = match material {
            // An even number of threads, so that the weave parity tiles.
            ProceduralMaterial::Fabric => ((s / 32.0).round() as u32).max(1) * 2,
            ProceduralMaterial::Corduroy => ((s / 24.0).round() as u32).max(2),
            ProceduralMaterial::Wood => ((s / 40.0).round() as u32).max(2),
        };
        Sample {
            material,
            size: s,
            seed,
            period: s / count as f32,
        }
    }

    fn gloss(&self) -> Gloss {
        match self.material {
            ProceduralMaterial::Fabric => Gloss {
                ks: 0.08,
                alpha: 0.45,
            },
            ProceduralMaterial::Corduroy => Gloss {
                ks: 0.05,
                alpha: 0.6,
            },
            ProceduralMaterial::Wood => Gloss {
                ks: 0.3,
                alpha: 0.12,
            },
        }
    }

    /// Ridge centres of the corduroy (columns), for tests.
    #[cfg(test)]
    pub(crate) fn ridge_period(&self) -> f32 {
        self.period
    }

    /// Height (texel units, ≥ 0) and albedo at (x, y).
    pub(crate) fn eval(&self, x: f32, y: f32) -> (f32, [f32; 3]) {
        let p = self.period;
        let x = x.rem_euclid(self.size);
        let y = y.rem_euclid(self.size);
        match self.material {
            ProceduralMaterial::Fabric => {
                let (r, a) = (0.24 * p, 0.1 * p);
                let half = 0.46 * p;
                let i = (x / p).floor();
                let j = (y / p).floor();
                let prof = |d: f32| (1.0 - (d / half).powi(2)).max(0.0).sqrt();
                // Warp i: on top where i + j is even.
                let dx = x - (i + 0.5) * p;
                let warp_z = r + a * (PI * (y / p - 0.5) + PI * i).cos() + r * prof(dx) - r;
                let warp = if dx.abs() < half {
                    r + a + warp_z
                } else {
                    f32::NEG_INFINITY
                };
                let dy = y - (j + 0.5) * p;
                let weft_z = r - a * (PI * (x / p - 0.5) + PI * j).cos() + r * prof(dy) - r;
                let weft = if dy.abs() < half {
                    r + a + weft_z
                } else {
                    f32::NEG_INFINITY
                };
                let (ii, jj) = (i as i64, j as i64);
                if warp <= 0.0 && weft <= 0.0 {
                    return (0.0, [0.04, 0.03, 0.03]);
                }
                if warp >= weft {
                    let v = 0.9 + 0.2 * rand01(self.seed, ii, -1) - 0.1;
                    let twist = 0.85 + 0.15 * (TAU * (y + 0.6 * dx) / (0.25 * p)).sin();
                    let k = v * twist * (0.6 + 0.4 * prof(dx));
                    (warp, [0.62 * k, 0.13 * k, 0.11 * k])
                } else {
                    let v = 0.9 + 0.2 * rand01(self.seed, -1, jj) - 0.1;
                    let twist = 0.85 + 0.15 * (TAU * (x - 0.6 * dy) / (0.25 * p)).sin();
                    let k = v * twist * (0.6 + 0.4 * prof(dy));
                    (weft, [0.80 * k, 0.72 * k, 0.52 * k])
                }
            }
            ProceduralMaterial::Corduroy => {
                let i = (x / p).floor();
                let d = (x - (i + 0.5) * p) / (0.46 * p);
                let dome = (1.0 - d * d).max(0.0).sqrt();
                // Pile: short random fibres, hashed per cell of a fine lattice.
                let pile = rand01(self.seed, (x * 2.0) as i64, (y * 0.5) as i64);
                let h = 0.32 * p * dome + 0.03 * p * pile * dome;
                let k = 0.55 + 0.45 * dome;
                (h, [0.36 * k * (0.9 + 0.2 * pile), 0.26 * k, 0.13 * k])
            }
            ProceduralMaterial::Wood => {
                let s = self.size;
                // Integer frequencies keep the grain periodic over the sample.
                let wave =
                    0.06 * s * (TAU * x / s).sin() + 0.025 * s * (TAU * 3.0 * x / s + 1.3).sin();
                let g = (y + wave) / p;
                let ring = g - g.floor();
                let late = ((ring - 0.55) / 0.3).clamp(0.0, 1.0);
                let late = late * late * (3.0 - 2.0 * late);
                let pore = rand01(
                    self.seed,
                    (x / 3.0).floor() as i64,
                    (g * 8.0).floor() as i64,
                );
                let groove = if pore > 0.85 && late > 0.3 { 0.6 } else { 0.0 };
                let h = 1.2 - groove + 0.2 * late;
                let e = [0.68, 0.47, 0.26];
                let l = [0.42, 0.25, 0.12];
                let mut c = [0.0; 3];
                for k in 0..3 {
                    c[k] = (e[k] * (1.0 - late) + l[k] * late) * (1.0 - 0.5 * groove);
                }
                (h, c)
            }
        }
    }
}

/// The height field sampled on a grid (2× oversampled) for fast marching, with normals.
struct HeightGrid {
    n: usize,
    scale: f32,
    h: Vec<f32>,
    hmax: f32,
}

impl HeightGrid {
    fn new(sample: &Sample, size: u32) -> HeightGrid {
        let n = size as usize * 2;
        let scale = 2.0;
        let h: Vec<f32> = (0..n * n)
            .into_par_iter()
            .map(|i| {
                sample
                    .eval(
                        ((i % n) as f32 + 0.5) / scale,
                        ((i / n) as f32 + 0.5) / scale,
                    )
                    .0
            })
            .collect();
        let hmax = h.iter().copied().fold(0.0, f32::max);
        HeightGrid { n, scale, h, hmax }
    }

    #[inline]
    fn at(&self, x: f32, y: f32) -> f32 {
        let n = self.n as i64;
        let fx = x * self.scale - 0.5;
        let fy = y * self.scale - 0.5;
        let (x0, y0) = (fx.floor(), fy.floor());
        let (tx, ty) = (fx - x0, fy - y0);
        let xi = (x0 as i64).rem_euclid(n) as usize;
        let yi = (y0 as i64).rem_euclid(n) as usize;
        let xj = (xi + 1) % self.n;
        let yj = (yi + 1) % self.n;
        let g = |a: usize, b: usize| self.h[b * self.n + a];
        (g(xi, yi) * (1.0 - tx) + g(xj, yi) * tx) * (1.0 - ty)
            + (g(xi, yj) * (1.0 - tx) + g(xj, yj) * tx) * ty
    }

    fn normal(&self, x: f32, y: f32) -> Vec3 {
        let e = 0.5 / self.scale;
        let dx = (self.at(x + e, y) - self.at(x - e, y)) / (2.0 * e);
        let dy = (self.at(x, y + e) - self.at(x, y - e)) / (2.0 * e);
        Vec3::new(-dx, -dy, 1.0).normalize()
    }

    /// First intersection of the ray from `o` along `d` (d.z < 0) with the height field.
    fn trace_down(&self, o: Vec3, d: Vec3) -> Vec3 {
        let step = 0.25 / d.truncate().length().max(-d.z);
        let mut t = 0.0;
        let mut prev = 0.0;
        loop {
            let p = o + d * t;
            if p.z <= self.at(p.x, p.y) || p.z <= 0.0 {
                // Bisect between the last point above and this one.
                let (mut lo, mut hi) = (prev, t);
                for _ in 0..8 {
                    let m = 0.5 * (lo + hi);
                    let q = o + d * m;
                    if q.z <= self.at(q.x, q.y) {
                        hi = m
                    } else {
                        lo = m
                    }
                }
                let q = o + d * hi;
                return Vec3::new(q.x, q.y, self.at(q.x, q.y));
            }
            prev = t;
            t += step;
        }
    }

    /// Whether the ray from `p` toward `l` (l.z > 0) leaves the height field unobstructed.
    fn lit(&self, p: Vec3, l: Vec3) -> bool {
        let horiz = l.truncate().length();
        if horiz < 1e-6 {
            return true;
        }
        let step = 0.25 / horiz.max(l.z);
        let mut t = step;
        loop {
            let q = p + l * t;
            if q.z > self.hmax {
                return true;
            }
            if q.z < self.at(q.x, q.y) - 1e-3 {
                return false;
            }
            t += step;
        }
    }
}

/// GGX specular f_s for unit local vectors around normal `n`.
fn ggx(n: Vec3, wi: Vec3, wo: Vec3, alpha: f32) -> f32 {
    let ci = n.dot(wi);
    let co = n.dot(wo);
    if ci <= 0.0 || co <= 0.0 {
        return 0.0;
    }
    let h = (wi + wo).normalize();
    let ch = n.dot(h).max(0.0);
    let a2 = alpha * alpha;
    let d = a2 / (PI * (ch * ch * (a2 - 1.0) + 1.0).powi(2));
    let g1 = |c: f32| 2.0 * c / (c + (a2 + (1.0 - a2) * c * c).sqrt());
    let f = 0.04 + 0.96 * (1.0 - wi.dot(h).max(0.0)).powi(5);
    d * g1(ci) * g1(co) * f / (4.0 * ci * co)
}

/// One view's visible surface: point, normal, albedo per output texel.
struct Visible {
    p: Vec<Vec3>,
    n: Vec<Vec3>,
    albedo: Vec<[f32; 3]>,
}

fn visible(sample: &Sample, grid: &HeightGrid, size: u32, wo: Vec3) -> Visible {
    let n = size as usize;
    let items: Vec<(Vec3, Vec3, [f32; 3])> = (0..n * n)
        .into_par_iter()
        .map(|i| {
            let (x, y) = ((i % n) as f32 + 0.5, (i / n) as f32 + 0.5);
            let p = if wo.z > 0.9999 {
                Vec3::new(x, y, grid.at(x, y))
            } else {
                let o = Vec3::new(x, y, 0.0) + wo * ((grid.hmax + 0.01) / wo.z);
                grid.trace_down(o, -wo)
            };
            (p, grid.normal(p.x, p.y), sample.eval(p.x, p.y).1)
        })
        .collect();
    Visible {
        p: items.iter().map(|t| t.0).collect(),
        n: items.iter().map(|t| t.1).collect(),
        albedo: items.iter().map(|t| t.2).collect(),
    }
}

/// Renders one slice (linear B·exposure, RGB row-major).
fn render(
    vis: &Visible,
    grid: &HeightGrid,
    gloss: Gloss,
    wi: Vec3,
    wo: Vec3,
    exposure: f32,
) -> Vec<f32> {
    let mut out = vec![0.0f32; vis.p.len() * 3];
    for (k, o) in out.chunks_exact_mut(3).enumerate() {
        let n = vis.n[k];
        let ci = n.dot(wi);
        if ci <= 0.0 || !grid.lit(vis.p[k] + n * 0.02, wi) {
            continue;
        }
        let spec = gloss.ks * ggx(n, wi, wo, gloss.alpha);
        let a = vis.albedo[k];
        for c in 0..3 {
            o[c] = exposure * ((1.0 - gloss.ks) * a[c] / PI + spec) * ci;
        }
    }
    out
}

fn ext(kind: FileKind) -> &'static str {
    match kind {
        FileKind::Jpeg => "jpg",
        FileKind::Png => "png",
        FileKind::Exr => "exr",
    }
}

/// Renders and writes the dataset into `out_dir` (created if needed; existing slice files are replaced).
pub fn measure(out_dir: &Path, opts: &GonioOptions) -> Result<GonioReport, BtfError> {
    let start = Instant::now();
    if !(4..=8192).contains(&opts.size) {
        return Err(BtfError::Options(format!(
            "slice size {} must be between 4 and 8192 texels",
            opts.size
        )));
    }
    if !(opts.exposure.is_finite() && opts.exposure > 0.0) {
        return Err(BtfError::Options(format!(
            "exposure {} must be a positive number",
            opts.exposure
        )));
    }
    opts.lights.check()?;
    opts.views.check()?;
    let slices = opts.lights.count() * opts.views.count();
    if slices > MAX_GONIO_SLICES {
        return Err(BtfError::Options(format!(
            "{} light × {} view directions make {slices} slices, more than the {MAX_GONIO_SLICES} a \
             synthetic dataset may have (Bonn's 81 × 81 make 6561); use fewer directions",
            opts.lights.count(),
            opts.views.count()
        )));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| BtfError::io(out_dir, &e))?;
    let lights = opts.lights.set();
    let views = opts.views.set();
    let conv = AzimuthConvention::BONN;
    let sample = Sample::new(opts.material, opts.size, opts.seed);
    let grid = HeightGrid::new(&sample, opts.size);
    let gloss = sample.gloss();
    let (nl, nv) = (lights.len(), views.len());
    let mut entries: Vec<Option<ManifestSlice>> = vec![None; nl * nv];
    let mut bytes = 0u64;
    for (v, &(tv, pv)) in views.angles_deg().iter().enumerate() {
        // Dataset angles → our local frame (s_u along columns, s_v along rows), Bonn orientation.
        let wo = conv.from_dataset(views.directions()[v]);
        let vis = visible(&sample, &grid, opts.size, wo);
        let folder = format!("tv{:03}_pv{:03}", tv.round() as i64, pv.round() as i64);
        let dir = out_dir.join(&folder);
        std::fs::create_dir_all(&dir).map_err(|e| BtfError::io(&dir, &e))?;
        let written: Vec<Result<(usize, ManifestSlice, u64), BtfError>> = (0..nl)
            .into_par_iter()
            .map(|l| {
                let (tl, pl) = lights.angles_deg()[l];
                let wi = conv.from_dataset(lights.directions()[l]);
                let img = render(&vis, &grid, gloss, wi, wo, opts.exposure);
                let idx = l * nv + v;
                let name = format!(
                    "{idx:05} tl{:03} pl{:03} tv{:03} pv{:03}.{}",
                    tl.round() as i64,
                    pl.round() as i64,
                    tv.round() as i64,
                    pv.round() as i64,
                    ext(opts.format)
                );
                let path = dir.join(&name);
                let b = image_io::write(
                    &path,
                    opts.size,
                    opts.size,
                    &img,
                    opts.format,
                    Encoding::Linear,
                )?;
                // The mean of what was stored (8-bit formats quantise and clip).
                let q = |x: f32| {
                    if opts.format == FileKind::Exr {
                        x
                    } else {
                        (x.clamp(0.0, 1.0) * 255.0 + 0.5).floor() / 255.0
                    }
                };
                let mut m = [0f64; 3];
                for t in img.chunks_exact(3) {
                    for c in 0..3 {
                        m[c] += q(t[c]) as f64;
                    }
                }
                let cnt = (img.len() / 3) as f64;
                let entry = ManifestSlice {
                    theta_light: tl,
                    phi_light: pl,
                    theta_view: tv,
                    phi_view: pv,
                    file: format!("{folder}/{name}"),
                    mean: Some([
                        (m[0] / cnt) as f32,
                        (m[1] / cnt) as f32,
                        (m[2] / cnt) as f32,
                    ]),
                };
                Ok((idx, entry, b))
            })
            .collect();
        for w in written {
            let (idx, e, b) = w?;
            entries[idx] = Some(e);
            bytes += b;
        }
    }
    let slices: Vec<ManifestSlice> = entries.into_iter().flatten().collect();
    if opts.write_manifest {
        let fl = lights.most_frontal();
        let fv = views.most_frontal();
        let m = Manifest {
            format_version: FORMAT_VERSION,
            width: opts.size,
            height: opts.size,
            encoding: Encoding::Linear,
            azimuth: conv,
            sample_size_mm: None,
            mean_color: slices[fl * nv + fv].mean,
            generator: Some(format!(
                "btf::gonio {:?} seed {} exposure {}",
                opts.material, opts.seed, opts.exposure
            )),
            slices,
        };
        let p = out_dir.join(MANIFEST_NAME);
        m.save(&p)?;
        bytes += std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
    }
    Ok(GonioReport {
        out_dir: out_dir.to_path_buf(),
        lights: nl,
        views: nv,
        slices: nl * nv,
        size: opts.size,
        bytes_written: bytes,
        elapsed: start.elapsed(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direction_specs_parse() {
        assert_eq!("bonn".parse::<DirectionSpec>().unwrap().set().len(), 81);
        assert_eq!("coarse".parse::<DirectionSpec>().unwrap().set().len(), 19);
        assert_eq!("frontal".parse::<DirectionSpec>().unwrap().set().len(), 1);
        assert_eq!("0:1, 45:8".parse::<DirectionSpec>().unwrap().set().len(), 9);
        assert!("0:1,95:4".parse::<DirectionSpec>().is_err());
        assert!("ring".parse::<DirectionSpec>().is_err());
    }

    #[test]
    fn samples_tile_periodically() {
        for m in [
            ProceduralMaterial::Fabric,
            ProceduralMaterial::Corduroy,
            ProceduralMaterial::Wood,
        ] {
            let s = Sample::new(m, 48, 3);
            for k in 0..50 {
                let (x, y) = (k as f32 * 0.97, k as f32 * 1.31);
                let a = s.eval(x, y);
                let b = s.eval(x + 48.0, y - 48.0);
                assert!((a.0 - b.0).abs() < 1e-3, "{m:?} height not periodic");
                assert!(a.0 >= 0.0 && a.1.iter().all(|c| (0.0..=1.0).contains(c)));
            }
        }
    }

    #[test]
    fn flat_lambert_closed_form() {
        // A Lambertian with unit normal: B = ρ/π · cos θ_i, unshadowed.
        let n = Vec3::Z;
        let wi = Vec3::new(0.5, 0.0, 0.75f32.sqrt());
        assert!(ggx(n, wi, Vec3::Z, 0.3) > 0.0);
        let vis = Visible {
            p: vec![Vec3::ZERO],
            n: vec![n],
            albedo: vec![[0.5, 0.5, 0.5]],
        };
        let grid = HeightGrid {
            n: 2,
            scale: 2.0,
            h: vec![0.0; 4],
            hmax: 0.0,
        };
        let out = render(
            &vis,
            &grid,
            Gloss {
                ks: 0.0,
                alpha: 0.5,
            },
            wi,
            Vec3::Z,
            1.0,
        );
        assert!((out[0] - 0.5 / PI * wi.z).abs() < 1e-6);
    }

    #[test]
    fn corduroy_shadows_fall_away_from_a_light_at_phi_zero() {
        // Bonn orientation: a light at φ = 0 sits toward the image's left edge, so on each vertical ridge
        // the left flank is lit and the right flank is dark (self-shadowed or facing away).
        let size = 32;
        let s = Sample::new(ProceduralMaterial::Corduroy, size, 1);
        let grid = HeightGrid::new(&s, size);
        let conv = AzimuthConvention::BONN;
        let wi = conv.from_dataset(crate::frame::Spherical::from_degrees(60.0, 0.0).to_local());
        assert!(wi.x < 0.0, "φ = 0 must point toward decreasing columns");
        let vis = visible(&s, &grid, size, Vec3::Z);
        let img = render(&vis, &grid, s.gloss(), wi, Vec3::Z, 1.0);
        let p = s.ridge_period();
        let (mut left, mut right) = (0.0, 0.0);
        for y in 0..size as usize {
            for x in 0..size as usize {
                let d = ((x as f32 + 0.5) / p).fract() - 0.5; // < 0: left of the ridge centre
                let v = img[(y * size as usize + x) * 3 + 1];
                if d < -0.1 {
                    left += v
                } else if d > 0.1 {
                    right += v
                }
            }
        }
        assert!(
            left > 2.0 * right,
            "left flank {left} vs right flank {right}"
        );
    }
}
