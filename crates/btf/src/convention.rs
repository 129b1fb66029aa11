//! The azimuth convention of a dataset: how its (θ, φ) relate to our texture frame (DESIGN.md §2).
//!
//! Our local frame has s_u along increasing image columns and s_v along increasing rows. A dataset's
//! direction vector is d = (sin θ cos φ_d, sin θ sin φ_d, cos θ) with its own azimuth φ_d. A convention
//! maps φ_geometric = atan2(s_v, s_u) to φ_d = (mirrored ? −φ : φ) + offset. Bonn UBO2003 slices have
//! φ_d = 0 toward the image's left edge and 90° toward its bottom edge: φ_d = atan2(s_v, −s_u), i.e.
//! mirrored with a 180° offset.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// How a dataset's azimuth relates to the geometric azimuth of the texture frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AzimuthConvention {
    /// Added to the (possibly mirrored) geometric azimuth, degrees.
    pub offset_deg: f32,
    /// Whether the geometric azimuth is negated before the offset.
    pub mirrored: bool,
}

impl AzimuthConvention {
    /// Bonn UBO2003: φ = atan2(s_v, −s_u) (φ = 0 toward the left image edge, 90° toward the bottom).
    pub const BONN: AzimuthConvention = AzimuthConvention {
        offset_deg: 180.0,
        mirrored: true,
    };
    /// Geometric: φ = atan2(s_v, s_u).
    pub const GEOMETRIC: AzimuthConvention = AzimuthConvention {
        offset_deg: 0.0,
        mirrored: false,
    };

    /// Local texture-frame vector → dataset-frame vector (same θ, dataset azimuth). Linear and length-preserving.
    #[inline]
    pub fn to_dataset(&self, s: Vec3) -> Vec3 {
        let y = if self.mirrored { -s.y } else { s.y };
        let (sn, cs) = self.offset_deg.to_radians().sin_cos();
        Vec3::new(cs * s.x - sn * y, sn * s.x + cs * y, s.z)
    }

    /// Dataset-frame vector → local texture-frame vector; the inverse of [`Self::to_dataset`].
    #[inline]
    pub fn from_dataset(&self, d: Vec3) -> Vec3 {
        let (sn, cs) = self.offset_deg.to_radians().sin_cos();
        let x = cs * d.x + sn * d.y;
        let y = -sn * d.x + cs * d.y;
        Vec3::new(x, if self.mirrored { -y } else { y }, d.z)
    }

    /// A precomputed 2×2 form of [`Self::to_dataset`] for the hot path.
    pub fn matrix(&self) -> DatasetMap {
        let ex = self.to_dataset(Vec3::X);
        let ey = self.to_dataset(Vec3::Y);
        DatasetMap {
            ex: [ex.x, ex.y],
            ey: [ey.x, ey.y],
        }
    }
}

impl Default for AzimuthConvention {
    fn default() -> Self {
        AzimuthConvention::BONN
    }
}

/// [`AzimuthConvention::to_dataset`] as a matrix: sin/cos evaluated once.
#[derive(Debug, Clone, Copy)]
pub struct DatasetMap {
    ex: [f32; 2],
    ey: [f32; 2],
}

impl DatasetMap {
    /// Local texture-frame vector → dataset-frame vector.
    #[inline]
    pub fn apply(&self, s: Vec3) -> Vec3 {
        Vec3::new(
            self.ex[0] * s.x + self.ey[0] * s.y,
            self.ex[1] * s.x + self.ey[1] * s.y,
            s.z,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Spherical;
    use proptest::prelude::*;

    #[test]
    fn bonn_azimuth_origin_points_to_left_edge_and_90_to_bottom() {
        let c = AzimuthConvention::BONN;
        // Toward the left image edge: decreasing column, s_u < 0.
        let left = Vec3::new(-1.0, 0.0, 1.0).normalize();
        let a = Spherical::from_local(c.to_dataset(left));
        assert!(
            a.phi.abs() < 1e-5 || (a.phi - std::f32::consts::TAU).abs() < 1e-5,
            "{}",
            a.phi
        );
        // Toward the bottom edge: increasing row, s_v > 0.
        let bottom = Vec3::new(0.0, 1.0, 1.0).normalize();
        let b = Spherical::from_local(c.to_dataset(bottom));
        assert!((b.phi.to_degrees() - 90.0).abs() < 1e-3);
    }

    proptest! {
        #[test]
        fn bonn_is_atan2_sv_minus_su(x in -1.0f32..1.0, y in -1.0f32..1.0, z in 0.0f32..1.0) {
            prop_assume!(x.abs() + y.abs() > 1e-3);
            let s = Vec3::new(x, y, z);
            let d = AzimuthConvention::BONN.to_dataset(s);
            let phi = Spherical::from_local(d).phi;
            let want = crate::frame::wrap_tau(y.atan2(-x));
            let e = (phi - want).abs();
            prop_assert!(e.min(std::f32::consts::TAU - e) < 1e-4);
        }

        #[test]
        fn conventions_invert(off in -360.0f32..360.0, m in any::<bool>(), v in prop::array::uniform3(-1.0f32..1.0)) {
            let c = AzimuthConvention { offset_deg: off, mirrored: m };
            let s = Vec3::from(v);
            prop_assert!((c.from_dataset(c.to_dataset(s)) - s).length() < 1e-5);
            prop_assert!((c.matrix().apply(s) - c.to_dataset(s)).length() < 1e-5);
        }
    }
}
