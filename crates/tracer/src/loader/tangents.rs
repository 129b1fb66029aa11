//! Tangents for normal-mapped primitives that come without a TANGENT attribute.

use crate::scene::triangle_geometry;
use glam::{Vec2, Vec3, Vec4};

/// Per-vertex tangents: the area-weighted sum of adjacent triangles' dP/du made orthogonal to the
/// vertex normal, with handedness w chosen so that (n × t)·w points toward *decreasing* v (glTF's
/// bitangent convention).
pub(super) fn generate_tangents(
    p: &[Vec3],
    n: &[Vec3],
    uv: &[Vec2],
    tris: &[[u32; 3]],
) -> Vec<Vec4> {
    let mut tu = vec![Vec3::ZERO; p.len()];
    let mut tv = vec![Vec3::ZERO; p.len()];
    for t in tris {
        if t.iter().any(|&i| i as usize >= p.len()) {
            continue;
        }
        let pp = t.map(|i| p[i as usize]);
        let uu = t.map(|i| uv[i as usize]);
        let (_, area, dpdu, dpdv, degenerate) = triangle_geometry(pp, Some(uu));
        if degenerate {
            continue;
        }
        for &i in t {
            tu[i as usize] += dpdu.normalize_or_zero() * area;
            tv[i as usize] += dpdv.normalize_or_zero() * area;
        }
    }
    (0..p.len())
        .map(|i| {
            let ni = n[i];
            let t = (tu[i] - ni * ni.dot(tu[i]))
                .try_normalize()
                .unwrap_or_else(|| btf::Frame::from_normal(ni).t_u);
            let w = if ni.cross(t).dot(-tv[i]) < 0.0 {
                -1.0
            } else {
                1.0
            };
            t.extend(w)
        })
        .collect()
}
