//! A BTF dataset mapped onto a glTF material: UV → enlarged texture → source texels, and the slices read there.

use super::bsdf::BtfBsdf;
use super::options::{BtfFilter, BtfIndirect, BtfMode};
use super::sampler::BtfSampler;
use crate::bsdf::{Bxdf, VertexContext};
use btf::{Btf, Slice, StripedCounter, Weights3};
use glam::{Vec2, Vec3};
use roller::TileSet;
use std::cell::Cell;
use std::f32::consts::PI;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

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
    pub(super) smooth: Option<Arc<Slice>>,
    pub(super) mean: Vec3,
    pub(super) sampler: Option<BtfSampler>,
    /// The dataset is resident factors (nothing to prefetch, no light weights to remember).
    pub(super) resident: bool,
    error: Mutex<Option<String>>,
    eval_calls: StripedCounter,
    eval_nanos_sampled: StripedCounter,
}

/// One in this many evaluations is timed; the total is scaled up (two clock reads per call would
/// cost a tenth of an evaluation; one call in 16 still spent 0.3 % of a demo render's CPU time in
/// the clock reads, a profile showed, and 1 in 256 leaves thousands of timed calls in any render
/// long enough for the figure to matter).
const TIMING_STRIDE: u64 = 256;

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
            BtfMode::Full => Some(BtfSampler::new(&btf, btf.slice_means()?)),
            _ => None,
        };
        let resident = btf.factors().is_some();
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
            resident,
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

    /// The material at a path vertex: [`BtfMaterial::at`] with the vertex's random bits (for the
    /// stochastic filter) and whether a bounce reached it, from the integrator's context.
    #[inline]
    pub fn at_vertex(&self, uv: Vec2, wo: Vec3, ctx: &mut VertexContext<'_>) -> BtfBsdf<'_> {
        let mut b = self.at(uv, wo);
        b.set_seed(ctx.random_bits());
        b.set_bounced(ctx.depth > 0);
        if self.resident && b.reads_slices() {
            // Resident factors: the spatial rows every evaluation at this vertex reads are known
            // now; their misses overlap the light sampling and shadow ray before the first
            // evaluation. Only where evaluating reads them (not a bounce under `Mean`).
            self.btf.prefetch_texels(&b.taps.0);
        }
        b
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
    pub(super) fn with_read_set<R>(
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

    pub(super) fn eval_full(&self, at: &BtfBsdf<'_>, wi: Vec3, views: &Weights3) -> Vec3 {
        let (seed, bounced) = (at.seed, at.bounced);
        // Resident factors look the light up straight into `lights` (no `Option` copy; see
        // `Btf::light_weights_above`); `eval` already returned zero below the horizon.
        let lights = if self.resident && wi.z > 0.0 {
            self.btf.light_weights_above(wi)
        } else {
            let Some(lights) = at.light_weights(wi) else {
                return Vec3::ZERO;
            };
            lights
        };
        let calls = self.eval_calls.add(1);
        // The material's setting first: it is the same at every call (a branch that predicts),
        // where `bounced` alternates along each path.
        if self.indirect == BtfIndirect::Mean && bounced {
            // Computed when the material was made (Full mode), so this only reads it.
            let Ok(means) = self.btf.slice_means() else {
                return Vec3::ZERO;
            };
            let (pairs, n) = btf::combine(&lights, views);
            return pairs[..n]
                .iter()
                .map(|&(l, v, w)| w * means.get(l, v))
                .sum();
        }
        let start = calls
            .is_multiple_of(TIMING_STRIDE)
            .then(std::time::Instant::now);
        let (texels, b) = (&at.taps.0, &at.taps.1);
        let or_record = |r: Result<Vec3, btf::BtfError>| match r {
            Ok(v) => v,
            Err(e) => {
                self.record_error(e.to_string());
                Vec3::ZERO
            }
        };
        let value = match (self.filter, self.btf.factors()) {
            // Resident factors, every pair: straight to the kernel (infallible: no `Result`, whose
            // copy of the value stalled on store forwarding).
            (BtfFilter::Exact, Some(f)) => f.eval_weights(&lights, views, texels, b),
            // Every pair: from the two weight sets, without listing the pairs (the same value).
            (BtfFilter::Exact, None) => or_record(self.btf.eval_weights(&lights, views, texels, b)),
            (BtfFilter::Stochastic, _) => {
                let (pairs, n) = btf::combine(&lights, views);
                or_record(self.with_read_set(&pairs[..n], seed, wi, |pairs| {
                    self.btf.eval_taps(pairs, texels, b)
                }))
            }
        };
        if let Some(start) = start {
            self.eval_nanos_sampled
                .add(start.elapsed().as_nanos() as u64);
        }
        value
    }

    pub(super) fn eval_smooth(&self, taps: &([(u32, u32); 4], [f32; 4]), wi: Vec3) -> Vec3 {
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
