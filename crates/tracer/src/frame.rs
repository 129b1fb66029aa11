//! Orthonormal shading frames.

use glam::Vec3;

/// An orthonormal frame (t, b, n). `b` may be either `n × t` or `t × n`: a mirrored UV island gives
/// a mirrored (left-handed) texture frame, as DESIGN.md §2 asks. Local coordinates are
/// `(w·t, w·b, w·n)`, so `z` is the cosine to the normal either way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// First tangent (t_u in the texture frame).
    pub t: Vec3,
    /// Second tangent (t_v in the texture frame).
    pub b: Vec3,
    /// Normal.
    pub n: Vec3,
}

impl Frame {
    /// Any right-handed frame around a unit normal (Duff et al. 2017, branch-free).
    pub fn from_normal(n: Vec3) -> Frame {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let t = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let bt = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { t, b: bt, n }
    }

    /// The frame with normal `n`, first tangent along `tangent` made orthogonal to `n`, and second
    /// tangent orthogonal to both on the side of `bitangent_hint`. `None` when `tangent` is
    /// (nearly) parallel to `n` or zero.
    pub fn from_tangents(n: Vec3, tangent: Vec3, bitangent_hint: Vec3) -> Option<Frame> {
        let t = (tangent - n * n.dot(tangent)).try_normalize()?;
        let b = n.cross(t);
        let b = if b.dot(bitangent_hint) < 0.0 { -b } else { b };
        Some(Frame { t, b, n })
    }

    /// World → local.
    #[inline]
    pub fn to_local(&self, w: Vec3) -> Vec3 {
        Vec3::new(w.dot(self.t), w.dot(self.b), w.dot(self.n))
    }

    /// Local → world.
    #[inline]
    pub fn to_world(&self, l: Vec3) -> Vec3 {
        self.t * l.x + self.b * l.y + self.n * l.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit(x: f32, y: f32, z: f32) -> Option<Vec3> {
        Vec3::new(x, y, z).try_normalize()
    }

    proptest! {
        #[test]
        fn from_normal_is_orthonormal(x in -1.0f32..1.0, y in -1.0f32..1.0, z in -1.0f32..1.0) {
            if let Some(n) = unit(x, y, z) {
                let f = Frame::from_normal(n);
                prop_assert!((f.t.length() - 1.0).abs() < 1e-4);
                prop_assert!((f.b.length() - 1.0).abs() < 1e-4);
                prop_assert!(f.t.dot(f.b).abs() < 1e-4);
                prop_assert!(f.t.dot(f.n).abs() < 1e-4);
                prop_assert!(f.b.dot(f.n).abs() < 1e-4);
                let w = Vec3::new(0.3, -0.5, 0.8);
                prop_assert!((f.to_world(f.to_local(w)) - w).length() < 1e-4);
            }
        }

        #[test]
        fn from_tangents_keeps_bitangent_side(
            x in -1.0f32..1.0, y in -1.0f32..1.0, z in -1.0f32..1.0, flip in proptest::bool::ANY
        ) {
            if let Some(n) = unit(x, y, z) {
                let f0 = Frame::from_normal(n);
                let hint = if flip { -f0.b } else { f0.b };
                let f = Frame::from_tangents(n, f0.t + n * 0.3, hint).unwrap();
                prop_assert!(f.b.dot(hint) > 0.99);
                prop_assert!((f.t - f0.t).length() < 1e-3);
            }
        }
    }
}
