//! Tangents for normal-mapped primitives that come without a TANGENT attribute: MikkTSpace, as
//! the glTF specification asks ("When tangents are not specified, client implementations SHOULD
//! calculate tangents using default MikkTSpace algorithms"), so that normal maps baked against
//! MikkTSpace tangents (Blender, Substance, xNormal) shade as they were baked.

use glam::{Vec2, Vec3, Vec4};

/// A primitive as the `mikktspace` crate reads it, with the tangents it writes.
struct Primitive<'a> {
    positions: &'a [Vec3],
    normals: &'a [Vec3],
    uvs: &'a [Vec2],
    triangles: &'a [[u32; 3]],
    tangents: Vec<Vec4>,
}

impl Primitive<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.triangles[face][vert] as usize
    }
}

impl mikktspace::Geometry for Primitive<'_> {
    fn num_faces(&self) -> usize {
        self.triangles.len()
    }

    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.positions[self.vertex(face, vert)].to_array()
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.normals[self.vertex(face, vert)].to_array()
    }

    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.uvs[self.vertex(face, vert)].to_array()
    }

    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        let i = self.vertex(face, vert);
        // MikkTSpace's sign is for a v axis pointing up the image; glTF's v points down it, which
        // mirrors the bitangent: glTF's w is the opposite sign.
        self.tangents[i] = Vec4::new(tangent[0], tangent[1], tangent[2], -tangent[3]);
    }
}

/// Per-vertex MikkTSpace tangents of a primitive in its own (mesh) space, in glTF's TANGENT
/// convention (xyz along +u, w so that (n × xyz)·w is the bitangent, toward *decreasing* v), to be
/// transformed like a TANGENT read from the file. All four slices are per vertex; every index in
/// `triangles` is below their length (the loader checked it) and the winding is the file's.
///
/// A vertex MikkTSpace gives no usable tangent (no triangle with area in UV space around it) gets
/// some tangent orthogonal to its normal, so shading stays finite.
pub(super) fn mikktspace_tangents(
    positions: &[Vec3],
    normals: &[Vec3],
    uvs: &[Vec2],
    triangles: &[[u32; 3]],
) -> Vec<Vec4> {
    let mut prim = Primitive {
        positions,
        normals,
        uvs,
        triangles,
        tangents: vec![Vec4::ZERO; positions.len()],
    };
    // The crate ports the C reference with unchecked arithmetic: call it only on input it handles
    // (at least one triangle), and never let a panic in it take the load down.
    if !triangles.is_empty() {
        let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            mikktspace::generate_tangents(&mut prim)
        }));
        if !matches!(ran, Ok(true)) {
            prim.tangents.iter_mut().for_each(|t| *t = Vec4::ZERO);
        }
    }
    prim.tangents
        .iter()
        .zip(normals)
        .map(|(&t, &n)| {
            let xyz = t.truncate();
            let usable = xyz.is_finite() && xyz.length_squared() > 1e-12 && t.w.is_finite();
            if usable {
                let w = if t.w < 0.0 { -1.0 } else { 1.0 };
                xyz.normalize().extend(w)
            } else {
                let n = n.try_normalize().unwrap_or(Vec3::Z);
                btf::Frame::from_normal(n).t_u.extend(1.0)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A planar quad with UVs along (+x, +y) or mirrored: the tangent is +x, and w follows
    /// glTF's rule that (n × t)·w points toward decreasing v.
    #[test]
    fn a_planar_quad_gets_its_u_axis_and_the_gltf_handedness() {
        let p = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let n = [Vec3::Z; 4];
        let tris = [[0, 1, 2], [0, 2, 3]];
        // v grows with y: n × t = +y points toward increasing v, so w = −1.
        let uv_up = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        // v grows with −y (the usual glTF layout of an image on an upright quad): w = +1.
        let uv_down = uv_up.map(|t| Vec2::new(t.x, 1.0 - t.y));
        for (uv, w) in [(uv_up, -1.0), (uv_down, 1.0)] {
            for t in mikktspace_tangents(&p, &n, &uv, &tris) {
                assert!((t.truncate() - Vec3::X).length() < 1e-5, "{t}");
                assert_eq!(t.w, w, "{uv:?}");
            }
        }
    }

    #[test]
    fn degenerate_input_still_gives_unit_tangents_orthogonal_to_the_normals() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(5.0, 5.0, 5.0)];
        let n = [Vec3::Z, Vec3::Z, Vec3::Z, Vec3::Y];
        // One triangle with all UVs equal, one vertex used by no triangle; and no triangles at all.
        for tris in [&[[0u32, 1, 2]][..], &[][..]] {
            let t = mikktspace_tangents(&p, &n, &[Vec2::ZERO; 4], tris);
            assert_eq!(t.len(), 4);
            for (t, n) in t.iter().zip(n) {
                assert!((t.truncate().length() - 1.0).abs() < 1e-5, "{t}");
                assert!(t.truncate().dot(n).abs() < 1e-5, "{t} vs {n}");
            }
        }
    }

    proptest! {
        /// A random triangle of a plane z = 0 whose UVs are an affine map of x, y: every tangent is
        /// the plane's direction of increasing u, and w says whether (n × t) points along −v.
        #[test]
        fn tangents_follow_increasing_u(
            a in -2.0f32..2.0, b in -2.0f32..2.0, c in -2.0f32..2.0, d in -2.0f32..2.0,
            q in prop::array::uniform6(-1.0f32..1.0),
        ) {
            let det = a * d - b * c;
            prop_assume!(det.abs() > 0.1);
            let p = [Vec3::new(q[0], q[1], 0.0), Vec3::new(q[2], q[3], 0.0), Vec3::new(q[4], q[5], 0.0)];
            let area = (p[1] - p[0]).cross(p[2] - p[0]).z;
            prop_assume!(area.abs() > 0.05);
            // (u, v) = M (x, y): u grows along the plane's gradient of u, (d, −c)/det after inversion.
            let uv = p.map(|p| Vec2::new(a * p.x + b * p.y, c * p.x + d * p.y));
            let grad_u = Vec3::new(a, b, 0.0);
            let grad_v = Vec3::new(c, d, 0.0);
            // dP/du is orthogonal to grad v and has positive dot with grad u.
            let dpdu = Vec3::new(d, -c, 0.0) / det;
            prop_assert!(dpdu.dot(grad_u) > 0.0);
            let tris = if area > 0.0 { [[0u32, 1, 2]] } else { [[0u32, 2, 1]] };
            for t in mikktspace_tangents(&p, &[Vec3::Z; 3], &uv, &tris) {
                prop_assert!((t.truncate() - dpdu.normalize()).length() < 1e-3, "{} vs {}", t, dpdu.normalize());
                let bitangent = Vec3::Z.cross(t.truncate()) * t.w;
                prop_assert!(bitangent.dot(grad_v) < 0.0, "w {} for det {}", t.w, det);
            }
        }
    }
}
