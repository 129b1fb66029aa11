//! Sampling warps from the unit square and the power heuristic.

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// Cosine-weighted direction on the local upper hemisphere (z up); pdf = cos θ / π.
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// The pdf (per steradian) of [`cosine_hemisphere`].
#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// Shirley–Chiu concentric mapping of the unit square onto the unit disk.
#[inline]
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    // θ = a in the first case and π/2 − a in the second, a in [−π/4, π/4], where
    // (cos θ, sin θ) = (sin a, cos a): one short polynomial pair instead of libm's sincos.
    if o.x.abs() > o.y.abs() {
        let (s, c) = sin_cos_quarter(PI / 4.0 * (o.y / o.x));
        Vec2::new(o.x * c, o.x * s)
    } else {
        let (s, c) = sin_cos_quarter(PI / 4.0 * (o.x / o.y));
        Vec2::new(o.y * s, o.y * c)
    }
}

/// (sin a, cos a) for a in [−π/4, π/4]: Cephes' `sinf`/`cosf` minimax polynomials on that
/// range (error below 2·10⁻⁷ absolute, a few ulp; test `quarter_sin_cos_is_accurate`), with no
/// range reduction since the concentric map's angle never leaves it.
#[inline]
pub fn sin_cos_quarter(a: f32) -> (f32, f32) {
    let z = a * a;
    let s = ((-1.951_529_6e-4 * z + 8.332_161e-3) * z - 1.666_665_5e-1) * z * a + a;
    let c = ((2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2) * z * z - 0.5 * z + 1.0;
    (s, c)
}

/// Uniform direction on the unit sphere; pdf = 1 / (4π).
#[inline]
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Uniform point on a triangle as barycentrics (b1, b2) for P = (1−b1−b2)·v0 + b1·v1 + b2·v2.
#[inline]
pub fn uniform_triangle(u: Vec2) -> Vec2 {
    // Square-root parametrisation (Osada et al.).
    let su = u.x.sqrt();
    Vec2::new(1.0 - su, u.y * su)
}

/// Veach's power heuristic (β = 2) for the technique with pdf `a` against one with pdf `b`.
#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    let a2 = a * a;
    let b2 = b * b;
    if a2.is_infinite() {
        return 1.0;
    }
    if a2 + b2 == 0.0 { 0.0 } else { a2 / (a2 + b2) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn warps_land_in_their_domains(x in 0.0f32..1.0, y in 0.0f32..1.0) {
            let u = Vec2::new(x, y);
            prop_assert!(concentric_disk(u).length() <= 1.0 + 1e-5);
            let h = cosine_hemisphere(u);
            prop_assert!((h.length() - 1.0).abs() < 1e-4 && h.z >= 0.0);
            prop_assert!((uniform_sphere(u).length() - 1.0).abs() < 1e-4);
            let b = uniform_triangle(u);
            prop_assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
        }
    }

    #[test]
    fn cosine_hemisphere_has_mean_cosine_two_thirds() {
        // E[cos θ] under pdf cos θ / π is ∫cos² θ dω / π = 2/3.
        let n = 256;
        let mut sum = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                sum += cosine_hemisphere(u).z as f64;
            }
        }
        let mean = sum / (n * n) as f64;
        assert!((mean - 2.0 / 3.0).abs() < 1e-3, "{mean}");
    }

    #[test]
    fn quarter_sin_cos_is_accurate() {
        let n = 100_000;
        let (mut es, mut ec) = (0.0f64, 0.0f64);
        for i in 0..=n {
            let a = (i as f64 / n as f64 * 2.0 - 1.0) * std::f64::consts::FRAC_PI_4;
            let (s, c) = sin_cos_quarter(a as f32);
            let a32 = a as f32 as f64;
            es = es.max((s as f64 - a32.sin()).abs());
            ec = ec.max((c as f64 - a32.cos()).abs());
        }
        assert!(es < 2e-7 && ec < 2e-7, "sin error {es:e}, cos error {ec:e}");
    }

    #[test]
    fn concentric_disk_matches_the_trigonometric_map() {
        // Shirley–Chiu with libm's sin and cos, in f64.
        let exact = |u: Vec2| {
            let (x, y) = (2.0 * u.x as f64 - 1.0, 2.0 * u.y as f64 - 1.0);
            let q = std::f64::consts::FRAC_PI_4;
            let (r, t) = if x.abs() > y.abs() {
                (x, q * (y / x))
            } else {
                (y, 2.0 * q - q * (x / y))
            };
            (r * t.cos(), r * t.sin())
        };
        let mut s = crate::sampler::Sampler::new(9, 0, 0);
        for _ in 0..100_000 {
            let u = s.next_2d();
            let d = concentric_disk(u);
            let (x, y) = exact(u);
            assert!(
                (d.x as f64 - x).abs() < 5e-7 && (d.y as f64 - y).abs() < 5e-7,
                "{u}"
            );
        }
    }

    #[test]
    fn power_heuristic_sums_to_one() {
        for (a, b) in [(1.0, 2.0), (0.1, 5.0), (3.0, 0.0)] {
            assert!((power_heuristic(a, b) + power_heuristic(b, a) - 1.0).abs() < 1e-6);
        }
    }
}
