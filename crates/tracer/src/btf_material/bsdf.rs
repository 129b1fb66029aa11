//! The per-hit BSDF of a BTF material.

use super::mapping::BtfMaterial;
use super::options::{BtfIndirect, BtfMode};
use crate::bsdf::{BsdfSample, Bxdf};
use btf::Weights3;
use glam::{Vec2, Vec3};
use std::cell::Cell;
use std::f32::consts::{FRAC_1_PI, PI};

/// A BTF material at one hit point: what [`crate::bsdf::BsdfModel`] holds for BTF surfaces. Made by
/// [`BtfMaterial::at`]; borrows the material, so building one per hit touches no shared counter.
#[derive(Clone, Debug)]
pub struct BtfBsdf<'a> {
    pub(super) material: &'a BtfMaterial,
    /// The local ω_o `views` belongs to.
    pub(super) wo: Vec3,
    /// Random bits of this path vertex, for [`super::BtfFilter::Stochastic`].
    pub(super) seed: u32,
    /// The vertex was reached by a bounce, for [`BtfIndirect::Mean`].
    pub(super) bounced: bool,
    /// View interpolation weights of `wo` (`Full` mode, above the horizon).
    pub(super) views: Option<Weights3>,
    /// The four source texels around the hit's UV and their bilinear weights (not `Preview`).
    pub(super) taps: ([(u32, u32); 4], [f32; 4]),
    /// The last local ω_i whose light weights were worked out, with them: a prefetch and the
    /// evaluation after it ask for the same ω_i.
    pub(super) lights: Cell<Option<(Vec3, Option<Weights3>)>>,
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
            && !(self.material.indirect == BtfIndirect::Mean && self.bounced)
    }

    /// Whether [`Bxdf::prefetch`] can load anything: decoded slices that evaluating reads
    /// (resident factors have nothing to load).
    #[inline]
    pub fn prefetches(&self) -> bool {
        !self.material.resident && self.reads_slices()
    }

    /// Marks the vertex as reached by a bounce rather than a camera ray.
    pub fn set_bounced(&mut self, bounced: bool) {
        self.bounced = bounced;
    }

    /// Light interpolation weights for local `wi` (remembered for the last `wi` asked about).
    #[inline]
    pub(super) fn light_weights(&self, wi: Vec3) -> Option<Weights3> {
        // Only the prefetch of decoded slices works them out ahead of the evaluation: resident
        // factors go straight to the lookup (the remembered copy never served them, and moving
        // it in and out of the cell cost a third of a lookup).
        if self.material.resident {
            return self.material.btf.light_weights(wi);
        }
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
    fn prefetch_slices(&self, wo: Vec3, wi: Vec3) {
        // Resident factors have nothing to load: skip the weights (the evaluation works them out).
        // Resident factors first: then the caller's frame transforms of ω_o and ω_i are dead.
        if self.material.resident || !self.reads_slices() || wi.z <= 0.0 || wo.z <= 0.0 {
            return;
        }
        self.with_views(wo, |views| {
            let Some(lights) = self.light_weights(wi) else {
                return;
            };
            let (pairs, n) = btf::combine(&lights, views);
            let m = self.material;
            m.with_read_set(&pairs[..n], self.seed, wi, |pairs| {
                m.btf.prefetch(pairs, &self.taps.0)
            });
        });
    }

    /// Draws local ω_i with its density, without evaluating: [`Bxdf::sample`] minus the value.
    fn draw_direction(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<(Vec3, f32)> {
        if wo.z <= 0.0 {
            return None;
        }
        let drawn = match &self.material.sampler {
            Some(s) => self.with_views(wo, |views| s.sample(views, u, uc)),
            None => None,
        };
        let (wi, pdf) = match drawn {
            Some(d) => d?,
            None => {
                let wi = crate::sampling::cosine_hemisphere(u);
                (wi, wi.z * FRAC_1_PI)
            }
        };
        (pdf > 0.0 && wi.z > 0.0).then_some((wi, pdf))
    }

    /// Calls `f` with the view weights for `wo` (`None` below the horizon): the ones made at the
    /// hit when `wo` is its ω_o (always, from the integrator), by reference, else worked out
    /// afresh. A reference, not a copy: copying the `Option` of 28 bytes, written field by field,
    /// stalled on store forwarding in every evaluation.
    #[inline(always)]
    fn with_views<R>(&self, wo: Vec3, f: impl FnOnce(&Weights3) -> R) -> Option<R> {
        if wo == self.wo {
            self.views.as_ref().map(f)
        } else {
            self.material.btf.view_weights(wo).as_ref().map(f)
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
            BtfMode::Full => self
                .with_views(wo, |views| m.eval_full(self, wi, views))
                .unwrap_or(Vec3::ZERO),
        }
    }

    /// Draws ω_i: the tabulated sampler for the full BTF, cosine sampling for the Lambertian
    /// stand-ins.
    fn sample(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<BsdfSample> {
        let (wi, pdf) = self.draw_direction(wo, u, uc)?;
        Some(BsdfSample {
            wi,
            f: self.eval(wo, wi),
            pdf,
        })
    }

    /// Evaluating reads up to 9 slices (or blends factors): test visibility first.
    fn is_expensive(&self) -> bool {
        self.reads_slices()
    }

    #[inline]
    fn prefetch(&self, wo: Vec3, wi: Vec3) {
        self.prefetch_slices(wo, wi);
    }

    fn sample_direction(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<(Vec3, f32)> {
        self.draw_direction(wo, u, uc)
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        match &self.material.sampler {
            Some(s) => self.with_views(wo, |views| s.pdf(views, wi)),
            None => None,
        }
        .unwrap_or(wi.z / PI)
    }
}
