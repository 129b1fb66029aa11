//! The scattering interface every material implements, and glTF 2.0's metallic-roughness BRDF.
//!
//! # Convention
//! All directions point away from the surface. [`Bxdf`] works in the local shading frame
//! (z = shading normal). `eval` returns **f(wo, wi)·cos θ_i** — the "projected" BSDF, i.e. the
//! reflected radiance per unit incident radiance per steradian. That is exactly what a measured
//! BTF slice stores (it already includes cos θ_i, DESIGN.md §3), so a BTF material returns its
//! texel value as it is. `sample` returns the same quantity for the sampled direction with its
//! solid-angle pdf; the path throughput is multiplied by `f / pdf`.

use crate::btf_material::BtfBsdf;
use crate::microfacet::{Ggx, reflect};
use crate::sampler::PixelSampler;
use crate::sampling::{cosine_hemisphere, cosine_hemisphere_pdf};
use btf::Frame;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// A sampled incident direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// The incident direction (toward the light), same space as the query.
    pub wi: Vec3,
    /// f(wo, wi)·cos θ_i, as [`Bxdf::eval`] would return it.
    pub f: Vec3,
    /// Solid-angle density of `wi`.
    pub pdf: f32,
}

/// A reflectance model in its local shading frame (z = normal). See the module docs for what
/// `eval` returns.
pub trait Bxdf {
    /// f(wo, wi)·cos θ_i; zero when either direction is below the horizon.
    fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3;
    /// Samples wi for wo from two uniform numbers `u` and a third `uc` for choosing a lobe.
    fn sample(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<BsdfSample>;
    /// The density `sample` draws wi with.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32;
    /// Whether an evaluation costs more than a shadow ray, so that light sampling should test
    /// visibility first and a sampled bounce should be evaluated after its ray is traced.
    fn is_expensive(&self) -> bool {
        false
    }
    /// Starts loading what evaluating (`wo`, `wi`) will read, so that its memory latency
    /// overlaps the caller's next step (a hint: never changes a value).
    #[inline]
    fn prefetch(&self, wo: Vec3, wi: Vec3) {
        let _ = (wo, wi);
    }
    /// Draws wi with its density, without evaluating: the direction and density
    /// [`Bxdf::sample`] gives for the same inputs. Expensive models override it to skip the value.
    fn sample_direction(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<(Vec3, f32)> {
        self.sample(wo, u, uc).map(|s| (s.wi, s.pdf))
    }
}

/// What a material may need to know about the path vertex it shades beyond the surface point:
/// how many scattering events came before it, and random bits of the path's own stream (drawn
/// only when a material asks for them, so models that need none leave the stream untouched).
pub struct VertexContext<'s> {
    /// Scattering events before this vertex (0: hit by a camera ray).
    pub depth: u32,
    sampler: Option<&'s mut PixelSampler>,
}

impl<'s> VertexContext<'s> {
    /// A vertex `depth` scattering events into the path whose stream is `sampler`.
    pub fn new(depth: u32, sampler: &'s mut PixelSampler) -> VertexContext<'s> {
        VertexContext {
            depth,
            sampler: Some(sampler),
        }
    }

    /// A camera vertex with no random stream (AOVs, previews): random bits are 0.
    pub fn camera() -> VertexContext<'static> {
        VertexContext {
            depth: 0,
            sampler: None,
        }
    }

    /// The next 32 random bits of the path's stream (0 without one).
    #[inline]
    pub fn random_bits(&mut self) -> u32 {
        self.sampler.as_mut().map_or(0, |s| s.next_u32())
    }
}

/// glTF 2.0 metallic-roughness BRDF (specification appendix B): a Lambertian base under a GGX
/// dielectric coat (f0 = 0.04, Schlick Fresnel weighting the layers), mixed by `metallic` with a
/// GGX conductor whose Schlick f0 is the base colour. KHR_materials_specular's factors scale the
/// dielectric Fresnel: f0 = min(0.04·specular_color, 1)·specular, f90 = specular (so
/// `specular = 0` leaves an exactly Lambertian dielectric).
#[derive(Clone, Copy, Debug)]
pub struct GltfBrdf {
    /// Linear base colour.
    pub base_color: Vec3,
    /// Metalness in [0, 1].
    pub metallic: f32,
    /// The GGX lobe (α = roughness²).
    pub ggx: Ggx,
    /// KHR_materials_specular `specularFactor` (1 without the extension).
    pub specular: f32,
    /// KHR_materials_specular `specularColorFactor` (1 without the extension).
    pub specular_color: Vec3,
}

impl GltfBrdf {
    /// From glTF parameters (perceptual roughness, so α = roughness²).
    pub fn new(base_color: Vec3, metallic: f32, roughness: f32) -> GltfBrdf {
        let r = roughness.clamp(0.0, 1.0);
        GltfBrdf {
            base_color: base_color.max(Vec3::ZERO),
            metallic: metallic.clamp(0.0, 1.0),
            ggx: Ggx::new(r * r),
            specular: 1.0,
            specular_color: Vec3::ONE,
        }
    }

    /// The same BRDF with KHR_materials_specular factors.
    pub fn with_specular(mut self, specular: f32, specular_color: Vec3) -> GltfBrdf {
        self.specular = specular.clamp(0.0, 1.0);
        self.specular_color = specular_color.max(Vec3::ZERO);
        self
    }

    /// Dielectric Schlick Fresnel for the weight `s` = (1 − |v·h|)⁵.
    #[inline]
    fn dielectric_fresnel(&self, s: f32) -> Vec3 {
        let f0 = (0.04 * self.specular_color).min(Vec3::ONE) * self.specular;
        f0 + (Vec3::splat(self.specular) - f0) * s
    }

    /// Probability of sampling the specular lobe for `wo`: its estimated share of the albedo.
    fn specular_probability(&self, wo: Vec3) -> f32 {
        let s = (1.0 - wo.z.clamp(0.0, 1.0)).powi(5);
        let f_dielectric = luminance(self.dielectric_fresnel(s));
        let f_metal = luminance(self.base_color + (Vec3::ONE - self.base_color) * s);
        let spec = (1.0 - self.metallic) * f_dielectric + self.metallic * f_metal;
        let diff = (1.0 - self.metallic) * (1.0 - f_dielectric) * luminance(self.base_color);
        if spec <= 0.0 {
            // No specular lobe at all (a KHR_materials_specular 0 dielectric): sample only the base.
            0.0
        } else if spec + diff <= 0.0 {
            0.5
        } else {
            (spec / (spec + diff)).clamp(0.05, 0.95)
        }
    }
}

/// Rec. 709 luminance of linear RGB.
#[inline]
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

impl Bxdf for GltfBrdf {
    fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        let Some(h) = (wo + wi).try_normalize() else {
            return Vec3::ZERO;
        };
        let vh = wo.dot(h).max(0.0);
        let s = (1.0 - vh).powi(5);
        // Specular term D·G / (4 |n·l| |n·v|), times cos θ_i.
        let spec = self.ggx.d(h) * self.ggx.g(wo, wi) / (4.0 * wo.z);
        let f_dielectric = self.dielectric_fresnel(s);
        let dielectric =
            self.base_color * (Vec3::ONE - f_dielectric) * (FRAC_1_PI * wi.z) + f_dielectric * spec;
        let f_metal = self.base_color + (Vec3::ONE - self.base_color) * s;
        let metal = f_metal * spec;
        dielectric * (1.0 - self.metallic) + metal * self.metallic
    }

    fn sample(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = if uc < self.specular_probability(wo) {
            let h = self.ggx.sample_visible(wo, u);
            reflect(wo, h)
        } else {
            cosine_hemisphere(u)
        };
        if wi.z <= 0.0 {
            return None;
        }
        let pdf = self.pdf(wo, wi);
        if pdf <= 0.0 || !pdf.is_finite() {
            return None;
        }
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
        let Some(h) = (wo + wi).try_normalize() else {
            return 0.0;
        };
        let ps = self.specular_probability(wo);
        let spec = self.ggx.visible_pdf(wo, h) / (4.0 * wo.dot(h).max(1e-8));
        ps * spec + (1.0 - ps) * cosine_hemisphere_pdf(wi.z)
    }
}

/// Lambertian reflection of a given albedo (used by tests and as a fallback).
#[derive(Clone, Copy, Debug)]
pub struct Lambert {
    /// Hemispherical reflectance.
    pub albedo: Vec3,
}

impl Bxdf for Lambert {
    #[inline]
    fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            Vec3::ZERO
        } else {
            self.albedo * (FRAC_1_PI * wi.z)
        }
    }
    #[inline]
    fn sample(&self, wo: Vec3, u: Vec2, _uc: f32) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = cosine_hemisphere(u);
        let pdf = cosine_hemisphere_pdf(wi.z);
        (pdf > 0.0).then(|| BsdfSample {
            wi,
            f: self.eval(wo, wi),
            pdf,
        })
    }
    #[inline]
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            0.0
        } else {
            cosine_hemisphere_pdf(wi.z)
        }
    }
}

/// A direction drawn by [`Bsdf::sample_deferred`], its value possibly still to be worked out.
#[derive(Clone, Copy, Debug)]
pub struct DeferredSample {
    /// World-space incident direction.
    pub wi: Vec3,
    /// Solid-angle density it was drawn with.
    pub pdf: f32,
    /// Local (ω_o, ω_i) to evaluate at, exactly as [`Bsdf::sample`] does.
    local: (Vec3, Vec3),
    /// The value, when it was cheap enough to compute at once.
    f: Option<Vec3>,
}

/// The reflectance models a surface can have.
#[derive(Clone, Debug)]
pub enum BsdfModel<'a> {
    /// glTF metallic-roughness.
    Gltf(GltfBrdf),
    /// Pure Lambertian.
    Lambert(Lambert),
    /// A measured BTF evaluated in the texture frame carried by [`Bsdf::frame`].
    Btf(BtfBsdf<'a>),
}

impl Bxdf for BsdfModel<'_> {
    #[inline]
    fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        match self {
            BsdfModel::Gltf(b) => b.eval(wo, wi),
            BsdfModel::Lambert(b) => b.eval(wo, wi),
            BsdfModel::Btf(b) => b.eval(wo, wi),
        }
    }
    #[inline(always)]
    fn sample(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<BsdfSample> {
        match self {
            BsdfModel::Gltf(b) => b.sample(wo, u, uc),
            BsdfModel::Lambert(b) => b.sample(wo, u, uc),
            BsdfModel::Btf(b) => b.sample(wo, u, uc),
        }
    }
    #[inline]
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            BsdfModel::Gltf(b) => b.pdf(wo, wi),
            BsdfModel::Lambert(b) => b.pdf(wo, wi),
            BsdfModel::Btf(b) => b.pdf(wo, wi),
        }
    }
    fn is_expensive(&self) -> bool {
        match self {
            BsdfModel::Gltf(b) => b.is_expensive(),
            BsdfModel::Lambert(b) => b.is_expensive(),
            BsdfModel::Btf(b) => b.is_expensive(),
        }
    }
    #[inline]
    fn prefetch(&self, wo: Vec3, wi: Vec3) {
        match self {
            BsdfModel::Gltf(b) => b.prefetch(wo, wi),
            BsdfModel::Lambert(b) => b.prefetch(wo, wi),
            BsdfModel::Btf(b) => b.prefetch(wo, wi),
        }
    }
    fn sample_direction(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<(Vec3, f32)> {
        match self {
            BsdfModel::Gltf(b) => b.sample_direction(wo, u, uc),
            BsdfModel::Lambert(b) => b.sample_direction(wo, u, uc),
            BsdfModel::Btf(b) => b.sample_direction(wo, u, uc),
        }
    }
}

/// A reflectance model placed on a surface: world-space wrapper around a [`BsdfModel`] with its
/// shading frame and the geometric normal (oriented toward the viewer) that rules out light
/// leaking through the surface when shading normals bend.
#[derive(Clone, Debug)]
pub struct Bsdf<'a> {
    /// The shading frame (the texture frame of DESIGN.md §2 with the shading normal as n).
    pub frame: Frame,
    /// Geometric normal on the side of `wo`.
    pub ng: Vec3,
    /// The model.
    pub model: BsdfModel<'a>,
}

impl Bsdf<'_> {
    /// f·cos θ_i for world-space directions; zero unless both lie on the viewer's side of the
    /// geometric normal (this BSDF reflects only). Always inlined: out of line its value came
    /// back through memory at every light sample.
    #[inline(always)]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        if wi.dot(self.ng) <= 0.0 || wo.dot(self.ng) <= 0.0 {
            return Vec3::ZERO;
        }
        self.model
            .eval(self.frame.to_local(wo), self.frame.to_local(wi))
    }

    /// False when [`Bsdf::eval`] is zero for geometric reasons alone (either direction below the
    /// geometric or the shading horizon); a cheap test before an expensive evaluation.
    #[inline]
    pub fn may_reflect(&self, wo: Vec3, wi: Vec3) -> bool {
        wi.dot(self.ng) > 0.0
            && wo.dot(self.ng) > 0.0
            && wi.dot(self.frame.n) > 0.0
            && wo.dot(self.frame.n) > 0.0
    }

    /// Whether an evaluation costs more than a shadow ray ([`Bxdf::is_expensive`]), so that
    /// light sampling should test visibility first.
    pub fn is_expensive(&self) -> bool {
        self.model.is_expensive()
    }

    /// Samples a world-space incident direction (always inlined, like [`Bsdf::eval`]).
    #[inline(always)]
    pub fn sample(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<BsdfSample> {
        let s = self.model.sample(self.frame.to_local(wo), u, uc)?;
        let wi = self.frame.to_world(s.wi);
        if wi.dot(self.ng) <= 0.0 {
            return None;
        }
        Some(BsdfSample {
            wi,
            f: s.f,
            pdf: s.pdf,
        })
    }

    /// True when sampling ignores its lobe-choice number (`uc` of [`Bsdf::sample`]).
    #[inline]
    pub fn is_single_lobe(&self) -> bool {
        matches!(self.model, BsdfModel::Lambert(_))
    }

    /// [`Bsdf::sample`] with the sample's weight f / pdf, the factor the path throughput takes.
    /// For a Lambertian model that is its albedo exactly (f = albedo·cos θ/π over pdf = cos θ/π),
    /// taken as it is instead of dividing (which rounds it by up to an ulp): the same estimator
    /// without two divisions on the path's dependency chain.
    #[inline]
    pub fn sample_weighted(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<(BsdfSample, Vec3)> {
        let s = self.sample(wo, u, uc)?;
        let weight = match &self.model {
            BsdfModel::Lambert(l) => l.albedo,
            _ => s.f / s.pdf,
        };
        Some((s, weight))
    }

    /// Starts loading what evaluating (`wo`, `wi`) will read ([`Bxdf::prefetch`]), so that its
    /// memory latency overlaps the caller's next step, e.g. the shadow ray towards `wi`.
    /// A no-op for analytic models; never changes a value.
    #[inline]
    pub fn prefetch(&self, wo: Vec3, wi: Vec3) {
        match &self.model {
            // Resident factors have nothing to load: skip the two frame transforms as well.
            BsdfModel::Btf(b) if !b.prefetches() => {}
            m => m.prefetch(self.frame.to_local(wo), self.frame.to_local(wi)),
        }
    }

    /// [`Bsdf::sample`] that, for an expensive BSDF ([`Bsdf::is_expensive`]), leaves the value
    /// for [`Bsdf::value`] and starts loading what that will read: the caller traces the sampled
    /// ray in between, which hides the memory latency. The same direction, density and value as
    /// [`Bsdf::sample`] for the same inputs.
    pub fn sample_deferred(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<DeferredSample> {
        match &self.model {
            b if b.is_expensive() => {
                let wo_local = self.frame.to_local(wo);
                let (wi_local, pdf) = b.sample_direction(wo_local, u, uc)?;
                let wi = self.frame.to_world(wi_local);
                if wi.dot(self.ng) <= 0.0 {
                    return None;
                }
                b.prefetch(wo_local, wi_local);
                Some(DeferredSample {
                    wi,
                    pdf,
                    local: (wo_local, wi_local),
                    f: None,
                })
            }
            _ => self.sample(wo, u, uc).map(|s| DeferredSample {
                wi: s.wi,
                pdf: s.pdf,
                local: (Vec3::ZERO, Vec3::ZERO),
                f: Some(s.f),
            }),
        }
    }

    /// The value f·cos θ_i of a [`Bsdf::sample_deferred`] sample of this BSDF.
    pub fn value(&self, s: &DeferredSample) -> Vec3 {
        s.f.unwrap_or_else(|| self.model.eval(s.local.0, s.local.1))
    }

    /// The density [`Self::sample`] draws world-space `wi` with.
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wi.dot(self.ng) <= 0.0 {
            return 0.0;
        }
        self.model
            .pdf(self.frame.to_local(wo), self.frame.to_local(wi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;
    use proptest::prelude::*;

    proptest! {
        /// What `sample` reports equals `eval` and `pdf` at the sampled direction.
        #[test]
        fn sample_agrees_with_eval_and_pdf(
            r in 0.05f32..1.0, m in 0.0f32..1.0, c in 0.0f32..1.0,
            ox in -1.0f32..1.0, oy in -1.0f32..1.0, oz in 0.05f32..1.0, seed in 0u64..1000
        ) {
            let b = GltfBrdf::new(Vec3::new(c, 0.5, 1.0 - c), m, r);
            let wo = Vec3::new(ox, oy, oz).normalize();
            let mut s = Sampler::new(seed, 0, 0);
            for _ in 0..8 {
                if let Some(smp) = b.sample(wo, s.next_2d(), s.next_f32()) {
                    let f = b.eval(wo, smp.wi);
                    let p = b.pdf(wo, smp.wi);
                    prop_assert!((f - smp.f).abs().max_element() <= 1e-4 * f.max_element().max(1.0));
                    prop_assert!((p - smp.pdf).abs() <= 1e-4 * p.max(1.0));
                    prop_assert!(smp.wi.z > 0.0 && (smp.wi.length() - 1.0).abs() < 1e-3);
                }
            }
        }

        /// A white conductor reflects at most what arrives (the separable Smith G loses energy,
        /// never adds it). The dielectric mix of appendix B is not energy-conserving at grazing
        /// angles (its (1 − F) factor uses the half vector of each wi), so it is not tested here.
        #[test]
        fn white_metal_albedo_at_most_one(r in 0.1f32..1.0, oz in 0.1f32..1.0) {
            let b = GltfBrdf::new(Vec3::ONE, 1.0, r);
            let wo = Vec3::new((1.0 - oz * oz).sqrt(), 0.0, oz);
            let mut s = Sampler::new(3, 1, 2);
            let n = 4000;
            let mut acc = Vec3::ZERO;
            for _ in 0..n {
                if let Some(smp) = b.sample(wo, s.next_2d(), s.next_f32()) {
                    acc += smp.f / smp.pdf;
                }
            }
            prop_assert!((acc / n as f32).max_element() < 1.05);
        }
    }

    proptest! {
        /// A dielectric with KHR_materials_specular 0 is Lambertian bit for bit (values, pdfs and
        /// samples), so the material may hand it to the cheaper [`Lambert`] without changing an image.
        #[test]
        fn zero_specular_is_exactly_lambertian(
            r in 0.0f32..1.0, c in prop::array::uniform3(0.0f32..1.0),
            sc in prop::array::uniform3(0.0f32..2.0), seed in any::<u64>()
        ) {
            let albedo = Vec3::from(c);
            let b = GltfBrdf::new(albedo, 0.0, r).with_specular(0.0, Vec3::from(sc));
            let l = Lambert { albedo };
            let mut s = Sampler::new(seed, 0, 0);
            for _ in 0..64 {
                let wo = crate::sampling::cosine_hemisphere(s.next_2d());
                let wi = crate::sampling::cosine_hemisphere(s.next_2d());
                let (fb, fl) = (b.eval(wo, wi), l.eval(wo, wi));
                prop_assert_eq!(fb.to_array().map(f32::to_bits), fl.to_array().map(f32::to_bits));
                prop_assert_eq!(b.pdf(wo, wi).to_bits(), l.pdf(wo, wi).to_bits());
                prop_assert_eq!(b.pdf(wo, -wi).to_bits(), l.pdf(wo, -wi).to_bits());
                let (u, uc) = (s.next_2d(), s.next_f32());
                let (sb, sl) = (b.sample(wo, u, uc), l.sample(wo, u, uc));
                prop_assert_eq!(sb.is_some(), sl.is_some());
                if let (Some(sb), Some(sl)) = (sb, sl) {
                    prop_assert_eq!(sb.wi.to_array().map(f32::to_bits), sl.wi.to_array().map(f32::to_bits));
                    prop_assert_eq!(sb.f.to_array().map(f32::to_bits), sl.f.to_array().map(f32::to_bits));
                    prop_assert_eq!(sb.pdf.to_bits(), sl.pdf.to_bits());
                }
            }
        }
    }

    #[test]
    fn lambert_limit_of_rough_dielectric_matches_diffuse_weight() {
        // Metallic 0: at normal incidence and normal exit, f·cos = c/π·(1−F)·cos + spec.
        let b = GltfBrdf::new(Vec3::splat(0.5), 0.0, 1.0);
        let wo = Vec3::Z;
        let f = b.eval(wo, Vec3::Z);
        let spec = b.ggx.d(Vec3::Z) * b.ggx.g(wo, wo) / 4.0;
        let expect = 0.5 * FRAC_1_PI * 0.96 + spec * 0.04;
        assert!((f.x - expect).abs() < 1e-6, "{f} vs {expect}");
    }
}
