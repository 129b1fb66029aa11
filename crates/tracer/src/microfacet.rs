//! The GGX (Trowbridge–Reitz) microfacet distribution with separable Smith masking, as glTF 2.0's
//! appendix B defines it, and Heitz's sampling of visible normals. Vectors are in the local shading
//! frame (z = normal).

use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Isotropic GGX with roughness α (glTF: α = perceptual roughness²).
#[derive(Clone, Copy, Debug)]
pub struct Ggx {
    /// The width parameter α.
    pub alpha: f32,
}

impl Ggx {
    /// Smallest α we trace: below it the lobe is a near-delta that floats cannot resolve.
    pub const MIN_ALPHA: f32 = 1e-3;

    /// GGX with `alpha` clamped to [`Self::MIN_ALPHA`], 1.
    pub fn new(alpha: f32) -> Ggx {
        Ggx {
            alpha: alpha.clamp(Self::MIN_ALPHA, 1.0),
        }
    }

    /// Normal distribution D(h).
    #[inline]
    pub fn d(&self, h: Vec3) -> f32 {
        if h.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let t = h.z * h.z * (a2 - 1.0) + 1.0;
        a2 / (PI * t * t)
    }

    /// Smith Λ(w).
    #[inline]
    pub fn lambda(&self, w: Vec3) -> f32 {
        let cos2 = w.z * w.z;
        if cos2 <= 0.0 {
            return f32::INFINITY;
        }
        let tan2 = ((1.0 - cos2) / cos2).max(0.0);
        0.5 * (-1.0 + (1.0 + self.alpha * self.alpha * tan2).sqrt())
    }

    /// Smith masking G1(w) = 1 / (1 + Λ(w)).
    #[inline]
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Separable masking–shadowing G(wo, wi) = G1(wo)·G1(wi) (glTF appendix B).
    #[inline]
    pub fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.g1(wo) * self.g1(wi)
    }

    /// Density of visible normals D_wo(h) = G1(wo)·max(0, wo·h)·D(h) / cos θ_o.
    #[inline]
    pub fn visible_pdf(&self, wo: Vec3, h: Vec3) -> f32 {
        if wo.z <= 0.0 {
            return 0.0;
        }
        self.g1(wo) * wo.dot(h).max(0.0) * self.d(h) / wo.z
    }

    /// Samples a visible normal for `wo` (Heitz 2018, "Sampling the GGX distribution of visible
    /// normals").
    pub fn sample_visible(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let a = self.alpha;
        let vh = Vec3::new(a * wo.x, a * wo.y, wo.z).normalize();
        let lensq = vh.x * vh.x + vh.y * vh.y;
        let t1 = if lensq > 1e-12 {
            Vec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt()
        } else {
            Vec3::X
        };
        let t2 = vh.cross(t1);
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        let p1 = r * phi.cos();
        let s = 0.5 * (1.0 + vh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
        let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        Vec3::new(a * nh.x, a * nh.y, nh.z.max(1e-6)).normalize()
    }
}

/// Mirror reflection of `w` about `h`.
#[inline]
pub fn reflect(w: Vec3, h: Vec3) -> Vec3 {
    2.0 * w.dot(h) * h - w
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ f dω over the upper hemisphere by the midpoint rule in (cos θ, φ), where dω = d(cos θ) dφ,
    /// which resolves narrow peaks around the normal; `f` gets h and its cos θ.
    fn hemisphere_integral(nt: usize, np: usize, f: impl Fn(Vec3, f64) -> f64) -> f64 {
        let mut sum = 0.0f64;
        for i in 0..nt {
            let c = (i as f64 + 0.5) / nt as f64;
            let s = (1.0 - c * c).sqrt();
            for j in 0..np {
                let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / np as f64;
                let h = Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, c as f32);
                sum += f(h, c);
            }
        }
        sum * (1.0 / nt as f64) * (2.0 * std::f64::consts::PI / np as f64)
    }

    /// ∫ D(h) cos θ_h dω = 1 (the projected microfacet area is the macro-surface area).
    #[test]
    fn ndf_is_normalised() {
        for &alpha in &[0.05f32, 0.2, 0.5, 1.0] {
            let g = Ggx::new(alpha);
            let integral = hemisphere_integral(4000, 8, |h, c| g.d(h) as f64 * c);
            let tol = if alpha < 0.1 { 2e-2 } else { 2e-3 };
            assert!((integral - 1.0).abs() < tol, "alpha {alpha}: {integral}");
        }
    }

    /// The visible-normal density integrates to one over the hemisphere of h.
    #[test]
    fn visible_normals_are_normalised() {
        let g = Ggx::new(0.4);
        let wo = Vec3::new(0.6, 0.1, 0.5).normalize();
        let integral = hemisphere_integral(1000, 200, |h, _| g.visible_pdf(wo, h) as f64);
        // Separable Smith G1 makes this exact only for the uncorrelated model: 1 within quadrature.
        assert!((integral - 1.0).abs() < 5e-3, "{integral}");
    }
}
