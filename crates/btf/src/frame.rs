//! The texture frame (t_u, t_v, n) of DESIGN.md §2 and spherical angles in it.
//!
//! t_u points along increasing texture u (image columns), t_v along increasing v (image rows, downward in the
//! image), n is the shading normal. The frame is orthonormal but may be left-handed: a mirrored UV island
//! mirrors the texture, so it must mirror the frame too.

use glam::{Vec3, Vec4};
use std::f32::consts::TAU;

/// An orthonormal texture frame in world space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Unit tangent along increasing u.
    pub t_u: Vec3,
    /// Unit tangent along increasing v, orthogonal to `t_u` and `n`; its sign follows ∂P/∂v.
    pub t_v: Vec3,
    /// Unit shading normal.
    pub n: Vec3,
}

/// Below this squared length a projected tangent counts as degenerate.
const DEGENERATE: f32 = 1e-20;

impl Frame {
    /// The frame with shading normal `n` (unit length, used as it is), t_u along `tangent` made
    /// orthogonal to `n`, and t_v = ±(n × t_u) on the side of `side`: orthonormal by construction,
    /// mirrored when `side` says so. `None` when `tangent` is zero, not finite or parallel to `n`.
    ///
    /// This is the renderer's frame at every hit: `tangent` is the interpolated TANGENT (with `side`
    /// from its w) or ∂P/∂u (with `side` = ∂P/∂v).
    pub fn from_tangents(n: Vec3, tangent: Vec3, side: Vec3) -> Option<Frame> {
        let t_u = (tangent - n * n.dot(tangent)).try_normalize()?;
        let t_v = n.cross(t_u);
        let t_v = if t_v.dot(side) < 0.0 { -t_v } else { t_v };
        Some(Frame { t_u, t_v, n })
    }

    /// Some right-handed frame around the unit normal `n` (used as it is), for surfaces without
    /// usable UVs (Duff et al. 2017, "Building an Orthonormal Basis, Revisited", branch-free).
    pub fn from_normal(n: Vec3) -> Frame {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let t_u = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t_v = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { t_u, t_v, n }
    }

    /// The frame of a triangle from its position derivatives ∂P/∂u, ∂P/∂v and the shading normal `n`
    /// (normalised here): [`Frame::from_tangents`] with t_u along ∂P/∂u and t_v on the side of ∂P/∂v.
    /// Returns `None` when the UV map is degenerate (zero-area in UV space, or derivatives parallel
    /// to n or to each other).
    pub fn from_uv_derivatives(dpdu: Vec3, dpdv: Vec3, n: Vec3) -> Option<Frame> {
        let n = n.try_normalize()?;
        let f = Frame::from_tangents(n, dpdu, dpdv)?;
        // What ∂P/∂v has outside the (t_u, n) plane: much shorter than ∂P/∂v means ∂P/∂v is (nearly)
        // parallel to t_u or n, and its side of the plane is rounding noise.
        let off_plane = (dpdv - n * n.dot(dpdv) - f.t_u * f.t_u.dot(dpdv)).length_squared();
        let floor = DEGENERATE.max(1e-6 * dpdv.length_squared());
        (off_plane > floor).then_some(f)
    }

    /// The frame from a glTF `TANGENT` attribute (xyz = tangent along +u, w = bitangent sign).
    ///
    /// glTF's bitangent `cross(n, tangent.xyz) * w` points toward *decreasing* v, so
    /// t_v = −(n × t_u)·w (DESIGN.md §2). Falls back to [`Frame::arbitrary`] for a degenerate tangent.
    pub fn from_tangent(n: Vec3, tangent: Vec4) -> Frame {
        let n = n.try_normalize().unwrap_or(Vec3::Z);
        let t = tangent.truncate();
        let w = if tangent.w < 0.0 { -1.0 } else { 1.0 };
        Frame::from_tangents(n, t, -(n.cross(t)) * w).unwrap_or_else(|| Frame::arbitrary(n))
    }

    /// Some right-handed orthonormal frame around `n` (normalised here; +z when it is zero).
    pub fn arbitrary(n: Vec3) -> Frame {
        Frame::from_normal(n.try_normalize().unwrap_or(Vec3::Z))
    }

    /// World direction → local coordinates s = (ω·t_u, ω·t_v, ω·n).
    #[inline]
    pub fn to_local(&self, w: Vec3) -> Vec3 {
        Vec3::new(w.dot(self.t_u), w.dot(self.t_v), w.dot(self.n))
    }

    /// Local coordinates → world direction.
    #[inline]
    pub fn to_world(&self, s: Vec3) -> Vec3 {
        self.t_u * s.x + self.t_v * s.y + self.n * s.z
    }

    /// True when the frame is mirrored ((t_u × t_v)·n < 0).
    pub fn is_mirrored(&self) -> bool {
        self.t_u.cross(self.t_v).dot(self.n) < 0.0
    }
}

/// Polar angle θ ∈ [0, π] from the normal and azimuth φ ∈ [0, 2π) from t_u toward t_v, in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spherical {
    /// Polar angle from the normal, radians.
    pub theta: f32,
    /// Azimuth, radians in [0, 2π).
    pub phi: f32,
}

impl Spherical {
    /// Angles of a local vector (need not be unit length; must be non-zero): θ = acos(s_n),
    /// φ = atan2(s_v, s_u) wrapped to [0, 2π).
    pub fn from_local(s: Vec3) -> Spherical {
        let s = s.normalize_or(Vec3::Z);
        Spherical {
            theta: s.z.clamp(-1.0, 1.0).acos(),
            phi: wrap_tau(s.y.atan2(s.x)),
        }
    }

    /// The unit local vector (sin θ cos φ, sin θ sin φ, cos θ).
    pub fn to_local(self) -> Vec3 {
        let (st, ct) = self.theta.sin_cos();
        let (sp, cp) = self.phi.sin_cos();
        Vec3::new(st * cp, st * sp, ct)
    }

    /// From angles in degrees.
    pub fn from_degrees(theta_deg: f32, phi_deg: f32) -> Spherical {
        Spherical {
            theta: theta_deg.to_radians(),
            phi: wrap_tau(phi_deg.to_radians()),
        }
    }
}

/// Wraps an angle in radians to [0, 2π).
pub fn wrap_tau(a: f32) -> f32 {
    let r = a.rem_euclid(TAU);
    // rem_euclid can return exactly TAU for tiny negative inputs after rounding.
    if r >= TAU { 0.0 } else { r }
}

/// Wraps an angle in degrees to [0, 360).
pub fn wrap_deg(a: f32) -> f32 {
    let r = a.rem_euclid(360.0);
    if r >= 360.0 { 0.0 } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit(a: f32, b: f32) -> Vec3 {
        Spherical { theta: a, phi: b }.to_local()
    }

    proptest! {
        #[test]
        fn angles_round_trip_through_frame(
            th in 0.0f32..1.5, ph in 0.0f32..TAU,
            dpdu in prop::array::uniform3(-2.0f32..2.0), dpdv in prop::array::uniform3(-2.0f32..2.0),
            na in 0.0f32..3.1, nb in 0.0f32..TAU,
        ) {
            let n = unit(na, nb);
            let Some(f) = Frame::from_uv_derivatives(Vec3::from(dpdu), Vec3::from(dpdv), n) else {
                return Ok(());
            };
            prop_assert!((f.t_u.dot(f.t_v)).abs() < 1e-4 && f.t_u.dot(f.n).abs() < 1e-4 && f.t_v.dot(f.n).abs() < 1e-4);
            let s = Spherical { theta: th, phi: ph };
            let w = f.to_world(s.to_local());
            let back = Spherical::from_local(f.to_local(w));
            prop_assert!((back.theta - th).abs() < 2e-3);
            if th > 0.01 {
                let d = (back.phi - ph).abs();
                prop_assert!(d.min(TAU - d) < 2e-3, "phi {} vs {}", back.phi, ph);
            }
        }

        #[test]
        fn mirrored_uv_frame_mirrors_phi(
            th in 0.05f32..1.5, ph in 0.0f32..TAU,
            dpdu in prop::array::uniform3(-2.0f32..2.0), dpdv in prop::array::uniform3(-2.0f32..2.0),
        ) {
            let n = Vec3::Z;
            let (du, dv) = (Vec3::from(dpdu), Vec3::from(dpdv));
            let (Some(f), Some(m)) = (Frame::from_uv_derivatives(du, dv, n), Frame::from_uv_derivatives(du, -dv, n)) else {
                return Ok(());
            };
            prop_assert!(f.is_mirrored() != m.is_mirrored());
            let w = unit(th, ph);
            let a = Spherical::from_local(f.to_local(w));
            let b = Spherical::from_local(m.to_local(w));
            prop_assert!((a.theta - b.theta).abs() < 1e-4);
            let d = (a.phi + b.phi).rem_euclid(TAU);
            prop_assert!(d.min(TAU - d) < 2e-3, "phi {} and {} are not mirror images", a.phi, b.phi);
        }

        #[test]
        fn tangent_frame_matches_derivative_frame(ph in 0.0f32..TAU, flip in any::<bool>()) {
            // A planar quad in the xy-plane, u along a rotated axis, v along its perpendicular (possibly mirrored).
            let n = Vec3::Z;
            let du = Vec3::new(ph.cos(), ph.sin(), 0.0);
            let s = if flip { -1.0 } else { 1.0 };
            let dv = n.cross(du) * s;
            let f = Frame::from_uv_derivatives(du, dv, n).unwrap();
            // glTF stores bitangent = cross(n, t)·w pointing toward decreasing v.
            let w = -s;
            let g = Frame::from_tangent(n, du.extend(w));
            prop_assert!((f.t_v - g.t_v).length() < 1e-5 && (f.t_u - g.t_u).length() < 1e-5);
        }

        #[test]
        fn from_normal_is_orthonormal_and_right_handed(x in -1.0f32..1.0, y in -1.0f32..1.0, z in -1.0f32..1.0) {
            if let Some(n) = Vec3::new(x, y, z).try_normalize() {
                let f = Frame::from_normal(n);
                prop_assert!((f.t_u.length() - 1.0).abs() < 1e-4);
                prop_assert!((f.t_v.length() - 1.0).abs() < 1e-4);
                prop_assert!(f.t_u.dot(f.t_v).abs() < 1e-4);
                prop_assert!(f.t_u.dot(f.n).abs() < 1e-4);
                prop_assert!(f.t_v.dot(f.n).abs() < 1e-4);
                prop_assert!(!f.is_mirrored());
                let w = Vec3::new(0.3, -0.5, 0.8);
                prop_assert!((f.to_world(f.to_local(w)) - w).length() < 1e-4);
            }
        }

        #[test]
        fn from_tangents_keeps_the_side_of_the_hint(
            x in -1.0f32..1.0, y in -1.0f32..1.0, z in -1.0f32..1.0, flip in any::<bool>()
        ) {
            if let Some(n) = Vec3::new(x, y, z).try_normalize() {
                let f0 = Frame::from_normal(n);
                let side = if flip { -f0.t_v } else { f0.t_v };
                let f = Frame::from_tangents(n, f0.t_u + n * 0.3, side).unwrap();
                prop_assert!(f.t_v.dot(side) > 0.99);
                prop_assert!((f.t_u - f0.t_u).length() < 1e-3);
                prop_assert_eq!(f.is_mirrored(), flip);
            }
        }
    }

    #[test]
    fn degenerate_uvs_are_rejected() {
        assert!(Frame::from_uv_derivatives(Vec3::ZERO, Vec3::X, Vec3::Z).is_none());
        assert!(Frame::from_uv_derivatives(Vec3::X, Vec3::X * 2.0, Vec3::Z).is_none());
        assert!(Frame::from_uv_derivatives(Vec3::Z, Vec3::X, Vec3::Z).is_none());
        let a = Frame::arbitrary(Vec3::new(0.3, -0.2, 0.9));
        assert!(a.t_u.dot(a.n).abs() < 1e-6 && !a.is_mirrored());
    }

    #[test]
    fn angles_of_axes() {
        let s = Spherical::from_local(Vec3::new(0.0, 1.0, 1.0));
        assert!((s.theta - std::f32::consts::FRAC_PI_4).abs() < 1e-6);
        assert!((s.phi - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!(Spherical::from_local(Vec3::new(0.0, -1.0, 0.0)).phi > 4.7);
    }
}
