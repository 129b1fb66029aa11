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
use btf::{Btf, Slice, StripedCounter, Weights3};
use glam::{Vec2, Vec3};
use roller::TileSet;
use std::cell::Cell;
use std::f32::consts::{FRAC_1_PI, PI, TAU};
use std::path::PathBuf;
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

/// How an evaluation combines the (up to 9) weighted slices of its light and view directions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BtfFilter {
    /// The weighted sum of every slice (the paper's interpolation, deterministic).
    #[default]
    Exact,
    /// One slice per evaluation, drawn with probability equal to its weight: the same value in
    /// expectation (so the same image, converged), a ninth of the slice reads per evaluation, and
    /// some noise that more samples per pixel remove. Stochastic texture filtering (Pharr et al.
    /// 2024) applied to the direction interpolation.
    Stochastic,
}

/// What a BTF vertex reached by a bounce (not by a camera ray) evaluates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BtfIndirect {
    /// The measured BTF, as at camera hits.
    #[default]
    Full,
    /// The spatial mean of each slice (from the dataset's mean reflectance table; no slice is
    /// read): the BTF filtered over the whole sample, as a texture is filtered over a ray's
    /// footprint, which after a bounce is wide. Directional behaviour is kept, texel detail in
    /// indirect light is not; renders with small budgets no longer decode slices for bounces.
    Mean,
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

    /// Draws local ω_i for the ω_o whose view interpolation weights are `views`
    /// ([`Btf::view_weights`]); returns it with its solid-angle density.
    pub fn sample(&self, views: &Weights3, u: Vec2, uc: f32) -> Option<(Vec3, f32)> {
        let wi = if uc < UNIFORM_FRACTION {
            let z = u.x;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = TAU * u.y;
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        } else {
            // Reuse uc to pick the view: remap the part above the uniform fraction to [0, 1).
            let mut x = (uc - UNIFORM_FRACTION) / (1.0 - UNIFORM_FRACTION);
            let mut pick = views[0].0;
            for &(v, w) in views {
                if w <= 0.0 {
                    continue;
                }
                pick = v;
                if x < w {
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
        let pdf = self.pdf(views, wi);
        (pdf > 0.0).then_some((wi, pdf))
    }

    /// The density [`Self::sample`] draws local `wi` with, for view weights `views`.
    pub fn pdf(&self, views: &Weights3, wi: Vec3) -> f32 {
        if wi.z <= 0.0 {
            return 0.0;
        }
        let phi = wi.y.atan2(wi.x).rem_euclid(TAU);
        let p = Vec2::new((phi / TAU).min(0.999_999), wi.z.min(0.999_999));
        let table: f32 = views
            .iter()
            .filter(|&&(_, w)| w > 0.0)
            .map(|&(v, w)| w * self.tables[v as usize].density(p))
            .sum::<f32>()
            / TAU;
        UNIFORM_FRACTION / TAU + (1.0 - UNIFORM_FRACTION) * table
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
    /// How slices are combined per evaluation (`Full` mode).
    pub filter: BtfFilter,
    /// What vertices reached by a bounce evaluate (`Full` mode).
    pub indirect: BtfIndirect,
    smooth: Option<Arc<Slice>>,
    mean: Vec3,
    sampler: Option<BtfSampler>,
    error: Mutex<Option<String>>,
    eval_calls: StripedCounter,
    eval_nanos_sampled: StripedCounter,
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
            filter: BtfFilter::Exact,
            indirect: BtfIndirect::Full,
            smooth,
            mean,
            sampler,
            error: Mutex::new(None),
            eval_calls: StripedCounter::default(),
            eval_nanos_sampled: StripedCounter::default(),
        })
    }

    /// The material with another slice filter.
    pub fn with_filter(mut self, filter: BtfFilter) -> BtfMaterial {
        self.filter = filter;
        self
    }

    /// The material with another rule for vertices reached by a bounce.
    pub fn with_indirect(mut self, indirect: BtfIndirect) -> BtfMaterial {
        self.indirect = indirect;
        self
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
        let (xi, yi) = ((x0 as i64).rem_euclid(w), (y0 as i64).rem_euclid(h));
        let taps = if xi + 1 < w && yi + 1 < h {
            self.tiles.lookup_quad(xi, yi)
        } else {
            // The quad wraps around the texture's edge.
            let (x1, y1) = ((xi + 1) % w, (yi + 1) % h);
            [
                self.tiles.lookup(xi, yi),
                self.tiles.lookup(x1, yi),
                self.tiles.lookup(xi, y1),
                self.tiles.lookup(x1, y1),
            ]
        };
        (
            taps,
            [
                (1.0 - tx) * (1.0 - ty),
                tx * (1.0 - ty),
                (1.0 - tx) * ty,
                tx * ty,
            ],
        )
    }

    /// The material at one hit: texture coordinate `uv` and local ω_o, with the view interpolation
    /// weights worked out once for every ω_i the integrator will ask about.
    #[inline]
    pub fn at(&self, uv: Vec2, wo: Vec3) -> BtfBsdf<'_> {
        BtfBsdf {
            material: self,
            wo,
            seed: 0,
            bounced: false,
            views: match self.mode {
                BtfMode::Full => self.btf.view_weights(wo),
                _ => None,
            },
            taps: match self.mode {
                BtfMode::Preview => ([(0, 0); 4], [0.0; 4]),
                _ => self.taps(uv),
            },
            lights: Cell::new(None),
        }
    }

    /// B(uv, ω_i, ω_o) — reflected radiance per unit incident radiance and solid angle, cos θ_i
    /// included — for local directions in the texture frame.
    pub fn eval(&self, uv: Vec2, wi: Vec3, wo: Vec3) -> Vec3 {
        self.at(uv, wo).eval(wo, wi)
    }

    /// Calls `f` with the (light, view, weight) triples an evaluation reads, out of the combined
    /// `pairs` of ω_i: all of them (exact filter) or the one the vertex's random bits draw
    /// (stochastic). Evaluation and prefetch both go through here, so they read the same slices.
    #[inline]
    fn with_read_set<R>(
        &self,
        pairs: &[(u32, u32, f32)],
        seed: u32,
        wi: Vec3,
        f: impl FnOnce(&[(u32, u32, f32)]) -> R,
    ) -> R {
        match self.filter {
            BtfFilter::Exact => f(pairs),
            BtfFilter::Stochastic => f(&[pick_pair(pairs, filter_random(seed, wi))]),
        }
    }

    fn eval_full(&self, at: &BtfBsdf<'_>, wi: Vec3, views: &Weights3) -> Vec3 {
        let (seed, bounced) = (at.seed, at.bounced);
        let Some(lights) = at.light_weights(wi) else {
            return Vec3::ZERO;
        };
        let calls = self.eval_calls.add(1);
        let (pairs, n) = btf::combine(&lights, views);
        if bounced && self.indirect == BtfIndirect::Mean {
            // Computed when the material was made (Full mode), so this only reads it.
            let Ok(means) = self.btf.mean_reflectance_table() else {
                return Vec3::ZERO;
            };
            let nv = self.btf.source().views().len();
            return pairs[..n]
                .iter()
                .map(|&(l, v, w)| w * means[l as usize * nv + v as usize])
                .sum();
        }
        let start = calls
            .is_multiple_of(TIMING_STRIDE)
            .then(std::time::Instant::now);
        let value = self.with_read_set(&pairs[..n], seed, wi, |pairs| {
            let guard = btf::pin();
            match self.btf.slices(&guard, pairs) {
                Ok(set) => set.taps(&at.taps.0, &at.taps.1),
                Err(e) => {
                    self.record_error(e.to_string());
                    Vec3::ZERO
                }
            }
        });
        if let Some(start) = start {
            self.eval_nanos_sampled
                .add(start.elapsed().as_nanos() as u64);
        }
        value
    }

    fn eval_smooth(&self, taps: &([(u32, u32); 4], [f32; 4]), wi: Vec3) -> Vec3 {
        let Some(s) = &self.smooth else {
            return Vec3::ZERO;
        };
        let (taps, wts) = taps;
        let mut acc = Vec3::ZERO;
        for (&(sx, sy), &wt) in taps.iter().zip(wts) {
            acc += wt * Vec3::from(s.texel(sx, sy));
        }
        acc * wi.z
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
        let calls = self.eval_calls.sum();
        let sampled = self.eval_nanos_sampled.sum();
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

/// A uniform number in [0, 1) from the vertex's random bits and ω_i: each light and each sampled
/// direction at a vertex draws independently, and the same inputs always give the same number.
#[inline]
fn filter_random(seed: u32, wi: Vec3) -> f32 {
    let bits =
        (wi.x.to_bits() as u64) << 32 ^ (wi.y.to_bits() as u64) << 11 ^ wi.z.to_bits() as u64;
    let h = crate::sampler::mix64(bits ^ (seed as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    (h >> 40) as f32 * (1.0 / 16_777_216.0)
}

/// The pair whose weight interval holds `u`, given weight 1 (weights sum to 1).
#[inline]
fn pick_pair(pairs: &[(u32, u32, f32)], mut u: f32) -> (u32, u32, f32) {
    let mut last = pairs.first().copied().unwrap_or((0, 0, 0.0));
    for &p in pairs {
        last = p;
        if u < p.2 {
            break;
        }
        u -= p.2;
    }
    (last.0, last.1, 1.0)
}

/// A BTF material at one hit point: what [`crate::bsdf::BsdfModel`] holds for BTF surfaces. Made by
/// [`BtfMaterial::at`]; borrows the material, so building one per hit touches no shared counter.
#[derive(Clone, Debug)]
pub struct BtfBsdf<'a> {
    material: &'a BtfMaterial,
    /// The local ω_o `views` belongs to.
    wo: Vec3,
    /// Random bits of this path vertex, for [`BtfFilter::Stochastic`].
    seed: u32,
    /// The vertex was reached by a bounce, for [`BtfIndirect::Mean`].
    bounced: bool,
    /// View interpolation weights of `wo` (`Full` mode, above the horizon).
    views: Option<Weights3>,
    /// The four source texels around the hit's UV and their bilinear weights (not `Preview`).
    taps: ([(u32, u32); 4], [f32; 4]),
    /// The last local ω_i whose light weights were worked out, with them: a prefetch and the
    /// evaluation after it ask for the same ω_i.
    lights: Cell<Option<(Vec3, Option<Weights3>)>>,
}

impl BtfBsdf<'_> {
    /// Gives the vertex its own random bits (the integrator draws them from the path's sampler),
    /// so that stochastic slice selection differs between samples of one pixel.
    pub fn set_seed(&mut self, seed: u32) {
        self.seed = seed;
    }

    /// Whether evaluating reads slices (the full BTF, at a camera vertex or with the full BTF at
    /// bounces).
    pub fn reads_slices(&self) -> bool {
        self.material.mode == BtfMode::Full
            && !(self.bounced && self.material.indirect == BtfIndirect::Mean)
    }

    /// Marks the vertex as reached by a bounce rather than a camera ray.
    pub fn set_bounced(&mut self, bounced: bool) {
        self.bounced = bounced;
    }

    /// Light interpolation weights for local `wi` (remembered for the last `wi` asked about).
    #[inline]
    fn light_weights(&self, wi: Vec3) -> Option<Weights3> {
        if let Some((w, l)) = self.lights.get()
            && w == wi
        {
            return l;
        }
        let l = self.material.btf.light_weights(wi);
        self.lights.set(Some((wi, l)));
        l
    }

    /// Starts loading the slices and texels an evaluation for local (`wo`, `wi`) will read, so
    /// that their memory latency overlaps whatever the caller does before evaluating (trace a
    /// ray). Does nothing unless evaluating reads slices; never changes a value.
    #[inline]
    pub fn prefetch(&self, wo: Vec3, wi: Vec3) {
        if !self.reads_slices() || wi.z <= 0.0 || wo.z <= 0.0 {
            return;
        }
        let (Some(views), Some(lights)) = (self.views(wo), self.light_weights(wi)) else {
            return;
        };
        let (pairs, n) = btf::combine(&lights, &views);
        let m = self.material;
        m.with_read_set(&pairs[..n], self.seed, wi, |pairs| {
            m.btf.prefetch(pairs, &self.taps.0)
        });
    }

    /// Draws local ω_i with its density, without evaluating: [`Bxdf::sample`] minus the value.
    pub fn sample_direction(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<(Vec3, f32)> {
        if wo.z <= 0.0 {
            return None;
        }
        let (wi, pdf) = match (&self.material.sampler, self.views(wo)) {
            (Some(s), Some(views)) => s.sample(&views, u, uc)?,
            _ => {
                let wi = crate::sampling::cosine_hemisphere(u);
                (wi, wi.z * FRAC_1_PI)
            }
        };
        (pdf > 0.0 && wi.z > 0.0).then_some((wi, pdf))
    }

    /// View weights for `wo`: the ones made at the hit when `wo` is its ω_o (always, from the
    /// integrator), else worked out afresh.
    #[inline]
    fn views(&self, wo: Vec3) -> Option<Weights3> {
        if wo == self.wo {
            self.views
        } else {
            self.material.btf.view_weights(wo)
        }
    }
}

impl Bxdf for BtfBsdf<'_> {
    fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return Vec3::ZERO;
        }
        let m = self.material;
        match m.mode {
            BtfMode::Preview => m.mean * wi.z,
            BtfMode::Smooth => m.eval_smooth(&self.taps, wi),
            BtfMode::Full => match self.views(wo) {
                Some(views) => m.eval_full(self, wi, &views),
                None => Vec3::ZERO,
            },
        }
    }

    /// Draws ω_i: the tabulated sampler for the full BTF, cosine sampling for the Lambertian
    /// stand-ins.
    fn sample(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<BsdfSample> {
        let (wi, pdf) = self.sample_direction(wo, u, uc)?;
        Some(BsdfSample {
            wi,
            f: self.eval(wo, wi),
            pdf,
        })
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        match (&self.material.sampler, self.views(wo)) {
            (Some(s), Some(views)) => s.pdf(&views, wi),
            _ => wi.z / PI,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::Bxdf;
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

    /// The full BTF on an identity tile map whose texture is the sample.
    fn full_material(b: &Arc<Btf>) -> BtfMaterial {
        let tiles = Arc::new(TileSet::identity(b.width(), b.height()));
        BtfMaterial::new(
            "m".into(),
            PathBuf::from("d"),
            b.clone(),
            tiles,
            (b.width(), b.height()),
            BtfMode::Full,
        )
        .unwrap()
    }

    /// A direction of the upper hemisphere, kept off the horizon.
    fn hemi(u: Vec2) -> Vec3 {
        let z = 0.05 + 0.95 * u.x;
        let r = (1.0 - z * z).sqrt();
        Vec3::new(r * (TAU * u.y).cos(), r * (TAU * u.y).sin(), z)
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
            let views = b.view_weights(wo).unwrap();
            // ∫ pdf dω by uniform hemisphere sampling.
            let n = 40_000;
            let mut integral = 0.0f64;
            for _ in 0..n {
                let u = rng.next_2d();
                let z = u.x;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let wi = Vec3::new(r * (TAU * u.y).cos(), r * (TAU * u.y).sin(), z);
                integral += (s.pdf(&views, wi) * TAU) as f64;
            }
            integral /= n as f64;
            assert!(
                (integral - 1.0).abs() < 0.03,
                "∫pdf = {integral} for wo {wo}"
            );
            for _ in 0..2000 {
                let (wi, pdf) = s.sample(&views, rng.next_2d(), rng.next_f32()).unwrap();
                assert!(wi.z > 0.0 && (wi.length() - 1.0).abs() < 1e-4);
                let again = s.pdf(&views, wi);
                assert!(
                    (pdf - again).abs() <= 1e-4 * pdf.max(1.0),
                    "{pdf} vs {again}"
                );
                assert!(pdf >= UNIFORM_FRACTION / TAU * 0.999);
            }
        }
    }

    /// The stochastic filter is unbiased: averaged over vertex seeds it gives the exact filter's
    /// value, for random texture coordinates and directions (5σ of the sample mean); and a measured
    /// pair (weight 1) gives the exact value for every seed.
    #[test]
    fn stochastic_filter_averages_to_the_exact_sum() {
        let (_dir, b) = dataset();
        let exact = full_material(&b);
        let stochastic = full_material(&b).with_filter(BtfFilter::Stochastic);
        let mut rng = Sampler::new(3, 0, 0);
        for _ in 0..40 {
            let (uv, wi, wo) = (rng.next_2d(), hemi(rng.next_2d()), hemi(rng.next_2d()));
            let want = exact.eval(uv, wi, wo);
            let n = 4000u32;
            let (mut sum, mut sum2) = (Vec3::ZERO, Vec3::ZERO);
            for seed in 0..n {
                let mut bsdf = stochastic.at(uv, wo);
                bsdf.set_seed(seed.wrapping_mul(0x9E37_79B9));
                let v = bsdf.eval(wo, wi);
                sum += v;
                sum2 += v * v;
            }
            let mean = sum / n as f32;
            let var = (sum2 / n as f32 - mean * mean).max(Vec3::ZERO);
            let tol = 5.0 * (var / n as f32).powf(0.5) + Vec3::splat(1e-6);
            assert!(
                (mean - want).abs().cmple(tol).all(),
                "stochastic mean {mean} vs exact {want} (tolerance {tol})"
            );
        }
        // A measured (light, view) pair: one slice of weight 1, so no noise at all.
        let src = b.source();
        let conv = src.convention();
        let wi = conv.from_dataset(src.lights().directions()[5]).normalize();
        let wo = conv.from_dataset(src.views().directions()[2]).normalize();
        let uv = Vec2::new(0.3, 0.6);
        let want = exact.eval(uv, wi, wo);
        for seed in 0..50 {
            let mut bsdf = stochastic.at(uv, wo);
            bsdf.set_seed(seed);
            assert!(
                (bsdf.eval(wo, wi) - want).abs().max_element()
                    <= 1e-6 * want.max_element().max(1.0)
            );
        }
    }

    /// `BtfIndirect::Mean` at a bounced vertex is the exact BTF averaged over the whole sample:
    /// the mean over every texel centre of the exact value, for random directions.
    #[test]
    fn mean_at_bounces_is_the_spatial_average_of_the_exact_btf() {
        let (_dir, b) = dataset();
        let (w, h) = (b.width(), b.height());
        let exact = full_material(&b);
        let mean = full_material(&b).with_indirect(BtfIndirect::Mean);
        let mut rng = Sampler::new(5, 0, 0);
        for _ in 0..20 {
            let (wi, wo) = (hemi(rng.next_2d()), hemi(rng.next_2d()));
            let mut avg = Vec3::ZERO;
            for y in 0..h {
                for x in 0..w {
                    let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                    avg += exact.eval(uv, wi, wo);
                }
            }
            avg /= (w * h) as f32;
            let mut bsdf = mean.at(rng.next_2d(), wo);
            bsdf.set_bounced(true);
            let got = bsdf.eval(wo, wi);
            assert!(
                (got - avg).abs().max_element() <= 1e-4 * avg.max_element().max(1e-3),
                "mean {got} vs spatial average {avg}"
            );
            // A camera vertex still sees the texels.
            let uv = Vec2::new(0.3, 0.7);
            assert_eq!(mean.at(uv, wo).eval(wo, wi), exact.eval(uv, wi, wo));
        }
    }

    /// Prefetching changes nothing: the same values, for every filter and at bounces, whether or
    /// not the slices are resident yet; and it loads nothing (no lookup, no miss, no decode).
    #[test]
    fn prefetch_changes_no_value_and_loads_nothing() {
        let (_dir, b) = dataset();
        let materials = [
            full_material(&b),
            full_material(&b).with_filter(BtfFilter::Stochastic),
            full_material(&b).with_indirect(BtfIndirect::Mean),
        ];
        b.cache().reset_stats();
        let mut rng = Sampler::new(11, 0, 0);
        for m in &materials {
            let (uv, wi, wo) = (rng.next_2d(), hemi(rng.next_2d()), hemi(rng.next_2d()));
            let before = b.stats();
            let bsdf = m.at(uv, wo);
            bsdf.prefetch(wo, wi);
            let after = b.stats();
            assert_eq!(
                (after.lookups, after.misses, after.resident_bytes),
                (before.lookups, before.misses, before.resident_bytes),
                "a prefetch loaded slices"
            );
        }
        for _ in 0..200 {
            let (uv, wi, wo) = (rng.next_2d(), hemi(rng.next_2d()), hemi(rng.next_2d()));
            let seed = rng.next_u32();
            for m in &materials {
                for bounced in [false, true] {
                    let mut plain = m.at(uv, wo);
                    plain.set_seed(seed);
                    plain.set_bounced(bounced);
                    let warned = plain.clone();
                    // Evaluating another direction after a prefetch: the weights remembered for
                    // the prefetched one must not leak into it.
                    let other = hemi(rng.next_2d());
                    warned.prefetch(wo, wi);
                    assert_eq!(warned.eval(wo, other), plain.eval(wo, other));
                    warned.prefetch(wo, wi);
                    assert_eq!(warned.eval(wo, wi), plain.eval(wo, wi));
                }
            }
        }
    }

    /// A deferred sample (direction now, value after the ray is traced) is the immediate sample:
    /// the same direction, density and value, bit for bit, on random frames and inputs.
    #[test]
    fn deferred_sample_is_the_immediate_sample() {
        use crate::bsdf::{Bsdf, BsdfModel};
        use crate::frame::Frame;
        let (_dir, b) = dataset();
        let materials = [
            full_material(&b),
            full_material(&b).with_filter(BtfFilter::Stochastic),
        ];
        let mut rng = Sampler::new(13, 0, 0);
        let mut deferred_some = 0;
        for _ in 0..300 {
            let n = (hemi(rng.next_2d()) + Vec3::new(0.3, -0.2, 0.1)).normalize();
            let frame = Frame::from_normal(n);
            let wo = frame.to_world(hemi(rng.next_2d()));
            let (uv, u, uc, seed) = (rng.next_2d(), rng.next_2d(), rng.next_f32(), rng.next_u32());
            for m in &materials {
                let mut model = m.at(uv, frame.to_local(wo));
                model.set_seed(seed);
                let bsdf = Bsdf {
                    frame,
                    ng: n,
                    model: BsdfModel::Btf(model),
                };
                let now = bsdf.sample(wo, u, uc);
                let later = bsdf.sample_deferred(wo, u, uc);
                match (now, later) {
                    (None, None) => {}
                    (Some(a), Some(d)) => {
                        assert_eq!((a.wi, a.pdf), (d.wi, d.pdf));
                        assert_eq!(a.f, bsdf.value(&d));
                        deferred_some += 1;
                    }
                    (a, d) => panic!("sample {a:?} but deferred {d:?}"),
                }
            }
        }
        assert!(deferred_some > 300, "only {deferred_some} samples compared");
    }
}
