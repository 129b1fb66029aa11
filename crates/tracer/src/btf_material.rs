//! The measured BTF material: per hit, UV → enlarged-texture texels → source texels (through the
//! roller tile set), the two directions in the texture frame, and the dataset's 9 weighted slices.
//!
//! A BTF texel already includes cos θ_i (DESIGN.md §3), which is exactly what [`Bxdf::eval`]
//! returns, so the value goes to the integrator as it is, for light sampling and for bounces alike.
//!
//! Sampling: a measured BTF has no analytic lobe to sample, and cosine sampling divides B by
//! cos θ_i, which blows up at grazing light where measured data are noisiest. We tabulate, for
//! every measured view direction, the dataset's mean reflectance over the light hemisphere on
//! equal-solid-angle bins, sample the views' tables mixed by the view interpolation weights, and
//! mix in a uniform-hemisphere fraction, so f/pdf ≤ 2π·B/ε stays bounded everywhere.

use crate::bsdf::{BsdfSample, Bxdf, luminance};
use crate::distribution::Distribution2D;
use btf::{Btf, Slice};
use glam::{Vec2, Vec3};
use roller::TileSet;
use std::f32::consts::{FRAC_1_PI, PI, TAU};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// How a BTF material is shown (paper §3.4 "disable data loading for preview", and `--smooth`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BtfMode {
    /// The measured BTF: 9 interpolated slices per evaluation.
    Full,
    /// No slice loading while rendering: a Lambertian of the dataset's mean colour.
    Preview,
    /// The smooth texture (slice nearest to frontal light and view) as a Lambertian albedo map,
    /// laid out by the same tile set, for BTF-versus-smooth comparisons (paper §4).
    Smooth,
}

/// Cos θ bins of the sampling tables (equal solid angle: uniform in cos θ).
const COS_BINS: usize = 16;
/// Azimuth bins of the sampling tables.
const PHI_BINS: usize = 32;
/// Probability of drawing from the uniform hemisphere instead of the tables.
const UNIFORM_FRACTION: f32 = 0.2;

/// Importance sampling of ω_i for a given ω_o from per-view tables of mean reflectance.
pub struct BtfSampler {
    tables: Vec<Distribution2D>,
}

impl BtfSampler {
    /// Builds one table per measured view from the dataset's per-slice mean colours
    /// (`means[light · views + view]`).
    pub fn new(btf: &Btf, means: &[Vec3]) -> BtfSampler {
        let source = btf.source();
        let convention = source.convention();
        let nv = source.views().len();
        let tables = (0..nv)
            .map(|v| {
                let wo = convention.from_dataset(source.views().directions()[v]);
                let mut w = vec![0.0f32; COS_BINS * PHI_BINS];
                for t in 0..COS_BINS {
                    let cos_t = (t as f32 + 0.5) / COS_BINS as f32;
                    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                    for p in 0..PHI_BINS {
                        let phi = (p as f32 + 0.5) / PHI_BINS as f32 * TAU;
                        let wi = Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
                        let value = btf
                            .weights(wi, wo.normalize())
                            .map(|(pairs, n)| {
                                pairs[..n]
                                    .iter()
                                    .map(|&(l, vv, wt)| {
                                        wt * luminance(means[l as usize * nv + vv as usize])
                                            .max(0.0)
                                    })
                                    .sum::<f32>()
                            })
                            .unwrap_or(0.0);
                        w[t * PHI_BINS + p] = value;
                    }
                }
                if w.iter().all(|&x| x <= 0.0) {
                    w.iter_mut().for_each(|x| *x = 1.0);
                }
                Distribution2D::new(&w, PHI_BINS, COS_BINS)
            })
            .collect();
        BtfSampler { tables }
    }

    /// The views and weights that interpolate `wo_local`.
    fn view_weights(btf: &Btf, wo_local: Vec3) -> ([(u32, f32); 3], usize) {
        let mut out = [(0u32, 0.0f32); 3];
        let mut n = 0;
        if let Some((pairs, count)) = btf.weights(Vec3::Z, wo_local) {
            for &(_, v, w) in &pairs[..count] {
                match out[..n].iter_mut().find(|(vv, _)| *vv == v) {
                    Some(slot) => slot.1 += w,
                    None if n < 3 => {
                        out[n] = (v, w);
                        n += 1;
                    }
                    None => {}
                }
            }
        }
        (out, n)
    }

    /// Draws ω_i (local) for ω_o; returns it with its solid-angle density.
    pub fn sample(&self, btf: &Btf, wo_local: Vec3, u: Vec2, uc: f32) -> Option<(Vec3, f32)> {
        if wo_local.z <= 0.0 {
            return None;
        }
        let (views, n) = Self::view_weights(btf, wo_local);
        let wi = if uc < UNIFORM_FRACTION || n == 0 {
            let z = u.x;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = TAU * u.y;
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        } else {
            // Reuse uc to pick the view: remap the part above the uniform fraction to [0, 1).
            let mut x = (uc - UNIFORM_FRACTION) / (1.0 - UNIFORM_FRACTION);
            let mut pick = views[n - 1].0;
            for &(v, w) in &views[..n] {
                if x < w {
                    pick = v;
                    break;
                }
                x -= w;
            }
            let (p, _) = self.tables[pick as usize].sample(u);
            let cos_t = p.y.clamp(0.0, 1.0);
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let phi = p.x * TAU;
            Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
        };
        let pdf = self.pdf_with(&views[..n], wi);
        (pdf > 0.0).then_some((wi, pdf))
    }

    /// The density [`Self::sample`] draws local `wi` with, for `wo_local`.
    pub fn pdf(&self, btf: &Btf, wo_local: Vec3, wi_local: Vec3) -> f32 {
        if wo_local.z <= 0.0 || wi_local.z <= 0.0 {
            return 0.0;
        }
        let (views, n) = Self::view_weights(btf, wo_local);
        self.pdf_with(&views[..n], wi_local)
    }

    fn pdf_with(&self, views: &[(u32, f32)], wi: Vec3) -> f32 {
        if wi.z <= 0.0 {
            return 0.0;
        }
        let uniform = 1.0 / TAU;
        if views.is_empty() {
            return uniform;
        }
        let phi = wi.y.atan2(wi.x).rem_euclid(TAU);
        let p = Vec2::new((phi / TAU).min(0.999_999), wi.z.min(0.999_999));
        let table: f32 = views
            .iter()
            .map(|&(v, w)| w * self.tables[v as usize].density(p))
            .sum::<f32>()
            / TAU;
        UNIFORM_FRACTION * uniform + (1.0 - UNIFORM_FRACTION) * table
    }
}

/// A BTF dataset placed on a glTF material.
pub struct BtfMaterial {
    /// glTF material name, for messages.
    pub name: String,
    /// The dataset folder.
    pub dir: PathBuf,
    /// The dataset, its interpolators and slice cache.
    pub btf: Arc<Btf>,
    /// Enlarged texture texel → source texel.
    pub tiles: Arc<TileSet>,
    /// Size of the enlarged texture spanning UV [0, 1]², texels.
    pub size: (u32, u32),
    /// What is rendered.
    pub mode: BtfMode,
    smooth: Option<Arc<Slice>>,
    mean: Vec3,
    sampler: Option<BtfSampler>,
    error: Mutex<Option<String>>,
    eval_calls: AtomicU64,
    eval_nanos_sampled: AtomicU64,
}

/// One in this many evaluations is timed; the total is scaled up (two clock reads per call would
/// cost a tenth of an evaluation).
const TIMING_STRIDE: u64 = 16;

impl BtfMaterial {
    /// Places `btf` with `tiles` on a material. `Full` builds the sampling tables from the
    /// dataset's mean reflectances; `Smooth` loads the smooth slice; `Preview` only the mean colour.
    pub fn new(
        name: String,
        dir: PathBuf,
        btf: Arc<Btf>,
        tiles: Arc<TileSet>,
        size: (u32, u32),
        mode: BtfMode,
    ) -> Result<BtfMaterial, btf::BtfError> {
        let mean = btf.mean_color()?;
        let smooth = match mode {
            BtfMode::Smooth => Some(btf.smooth_slice()?),
            _ => None,
        };
        let sampler = match mode {
            BtfMode::Full => Some(BtfSampler::new(&btf, btf.mean_reflectance_table()?)),
            _ => None,
        };
        Ok(BtfMaterial {
            name,
            dir,
            btf,
            tiles,
            size: (size.0.max(1), size.1.max(1)),
            mode,
            smooth,
            mean,
            sampler,
            error: Mutex::new(None),
            eval_calls: AtomicU64::new(0),
            eval_nanos_sampled: AtomicU64::new(0),
        })
    }

    /// The four source texels around `uv` and their bilinear weights: texel i of the enlarged
    /// texture has its centre at (i + ½)/W, the texture repeats, and each enlarged texel maps to
    /// its source texel through the tile set (DESIGN.md §7).
    #[inline]
    pub fn taps(&self, uv: Vec2) -> ([(u32, u32); 4], [f32; 4]) {
        let (w, h) = (self.size.0 as i64, self.size.1 as i64);
        // f64: UVs far outside [0, 1] times a large texture lose texel precision in f32.
        let x = uv.x as f64 * w as f64 - 0.5;
        let y = uv.y as f64 * h as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (tx, ty) = ((x - x0) as f32, (y - y0) as f32);
        let (xi, yi) = (x0 as i64, y0 as i64);
        let at = |dx: i64, dy: i64| {
            self.tiles
                .lookup((xi + dx).rem_euclid(w), (yi + dy).rem_euclid(h))
        };
        (
            [at(0, 0), at(1, 0), at(0, 1), at(1, 1)],
            [
                (1.0 - tx) * (1.0 - ty),
                tx * (1.0 - ty),
                (1.0 - tx) * ty,
                tx * ty,
            ],
        )
    }

    /// B(uv, ω_i, ω_o) — reflected radiance per unit incident radiance and solid angle, cos θ_i
    /// included — for local directions in the texture frame.
    pub fn eval(&self, uv: Vec2, wi: Vec3, wo: Vec3) -> Vec3 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return Vec3::ZERO;
        }
        match self.mode {
            BtfMode::Preview => self.mean * wi.z,
            BtfMode::Smooth => {
                let Some(s) = &self.smooth else {
                    return Vec3::ZERO;
                };
                let (taps, wts) = self.taps(uv);
                let mut acc = Vec3::ZERO;
                for (&(sx, sy), &wt) in taps.iter().zip(&wts) {
                    acc += wt * Vec3::from(s.texel(sx, sy));
                }
                acc * wi.z
            }
            BtfMode::Full => {
                let calls = self.eval_calls.fetch_add(1, Ordering::Relaxed);
                let start = calls
                    .is_multiple_of(TIMING_STRIDE)
                    .then(std::time::Instant::now);
                let value = match self.btf.prepare(wi, wo) {
                    Ok(Some(set)) => {
                        let (taps, wts) = self.taps(uv);
                        let mut acc = Vec3::ZERO;
                        for (&(sx, sy), &wt) in taps.iter().zip(&wts) {
                            acc += wt * set.texel(sx as i64, sy as i64);
                        }
                        acc
                    }
                    Ok(None) => Vec3::ZERO,
                    Err(e) => {
                        self.record_error(e.to_string());
                        Vec3::ZERO
                    }
                };
                if let Some(start) = start {
                    self.eval_nanos_sampled
                        .fetch_add(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
                }
                value
            }
        }
    }

    /// Draws ω_i for ω_o (local): the tabulated sampler for the full BTF, cosine sampling for the
    /// Lambertian stand-ins.
    pub fn sample(&self, uv: Vec2, wo: Vec3, u: Vec2, uc: f32) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let (wi, pdf) = match &self.sampler {
            Some(s) => s.sample(&self.btf, wo, u, uc)?,
            None => {
                let wi = crate::sampling::cosine_hemisphere(u);
                (wi, wi.z * FRAC_1_PI)
            }
        };
        if pdf <= 0.0 || wi.z <= 0.0 {
            return None;
        }
        Some(BsdfSample {
            wi,
            f: self.eval(uv, wi, wo),
            pdf,
        })
    }

    /// The density [`Self::sample`] draws local `wi` with.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        match &self.sampler {
            Some(s) => s.pdf(&self.btf, wo, wi),
            None => wi.z / PI,
        }
    }

    /// The reflectance shown by `--aov albedo`: the mean colour as a hemispherical albedo.
    pub fn albedo(&self, uv: Vec2) -> Vec3 {
        match (&self.smooth, self.mode) {
            (Some(s), BtfMode::Smooth) => {
                let (taps, wts) = self.taps(uv);
                taps.iter()
                    .zip(&wts)
                    .map(|(&(sx, sy), &wt)| wt * Vec3::from(s.texel(sx, sy)))
                    .sum::<Vec3>()
                    * PI
            }
            _ => self.mean * PI,
        }
    }

    fn record_error(&self, message: String) {
        if let Ok(mut slot) = self.error.lock() {
            slot.get_or_insert(message);
        }
    }

    /// The first slice error met while rendering (a corrupt or vanished file), if any.
    pub fn take_error(&self) -> Option<String> {
        self.error.lock().ok().and_then(|mut e| e.take())
    }

    /// Estimated wall time spent in BTF evaluation, summed over threads, and the call count.
    pub fn eval_time(&self) -> (std::time::Duration, u64) {
        let calls = self.eval_calls.load(Ordering::Relaxed);
        let sampled = self.eval_nanos_sampled.load(Ordering::Relaxed);
        (
            std::time::Duration::from_nanos(sampled.saturating_mul(TIMING_STRIDE)),
            calls,
        )
    }
}

impl std::fmt::Debug for BtfMaterial {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BtfMaterial")
            .field("name", &self.name)
            .field("dir", &self.dir)
            .field("size", &self.size)
            .field("mode", &self.mode)
            .finish()
    }
}

/// A BTF material at one hit point: what [`crate::bsdf::BsdfModel`] holds for BTF surfaces.
#[derive(Clone, Debug)]
pub struct BtfBsdf {
    /// The material.
    pub material: Arc<BtfMaterial>,
    /// TEXCOORD_0 at the hit.
    pub uv: Vec2,
}

impl Bxdf for BtfBsdf {
    fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        self.material.eval(self.uv, wi, wo)
    }
    fn sample(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<BsdfSample> {
        self.material.sample(self.uv, wo, u, uc)
    }
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.material.pdf(wo, wi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;

    fn dataset() -> (tempfile::TempDir, Arc<Btf>) {
        let dir = tempfile::tempdir().unwrap();
        let opts = btf::SynthOptions {
            material: btf::SynthMaterial::Corduroy,
            size: 8,
            lights: btf::DirectionSpec::coarse(),
            views: btf::DirectionSpec::coarse(),
            format: btf::FileKind::Png,
            ..btf::SynthOptions::default()
        };
        btf::synthesize(dir.path(), &opts).unwrap();
        let b = Btf::open(dir.path(), btf::BtfOptions::default()).unwrap();
        (dir, Arc::new(b))
    }

    /// The tabulated sampler is a density: it integrates to one over the hemisphere, `sample`
    /// reports the density `pdf` gives, and f/pdf stays bounded by 2π·B/ε.
    #[test]
    fn tabulated_sampler_is_a_bounded_density() {
        let (_dir, b) = dataset();
        let table = b.mean_reflectance_table().unwrap().to_vec();
        let s = BtfSampler::new(&b, &table);
        let mut rng = Sampler::new(7, 0, 0);
        for k in 0..6 {
            let t = 0.1 + 1.3 * k as f32 / 6.0;
            let wo = Vec3::new(t.sin() * 0.6, t.sin() * 0.8, t.cos()).normalize();
            // ∫ pdf dω by uniform hemisphere sampling.
            let n = 40_000;
            let mut integral = 0.0f64;
            for _ in 0..n {
                let u = rng.next_2d();
                let z = u.x;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let wi = Vec3::new(r * (TAU * u.y).cos(), r * (TAU * u.y).sin(), z);
                integral += (s.pdf(&b, wo, wi) * TAU) as f64;
            }
            integral /= n as f64;
            assert!(
                (integral - 1.0).abs() < 0.03,
                "∫pdf = {integral} for wo {wo}"
            );
            for _ in 0..2000 {
                let (wi, pdf) = s.sample(&b, wo, rng.next_2d(), rng.next_f32()).unwrap();
                assert!(wi.z > 0.0 && (wi.length() - 1.0).abs() < 1e-4);
                let again = s.pdf(&b, wo, wi);
                assert!(
                    (pdf - again).abs() <= 1e-4 * pdf.max(1.0),
                    "{pdf} vs {again}"
                );
                assert!(pdf >= UNIFORM_FRACTION / TAU * 0.999);
            }
        }
    }
}
