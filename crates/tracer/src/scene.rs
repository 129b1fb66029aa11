//! The flat, world-space scene: vertices, triangles with precomputed texture-frame derivatives,
//! material slots, texture images, cameras and punctual lights. [`crate::loader`] fills it from
//! glTF; [`SceneBuilder`] lets code (tests, benchmarks) build one directly.

use crate::camera::CameraDesc;
use crate::interaction::SurfaceInteraction;
use crate::light::PunctualLight;
use crate::material::MaterialSlot;
use crate::texture::Image;
use btf::Frame;
use glam::{Vec2, Vec3, Vec4};
use std::path::PathBuf;

/// One vertex in world space.
#[derive(Clone, Copy, Debug, Default)]
pub struct Vertex {
    /// Position.
    pub p: Vec3,
    /// Unit shading normal (zero when the mesh has none: the triangle's flat normal is used).
    pub n: Vec3,
    /// TEXCOORD_0, TEXCOORD_1.
    pub uv: [Vec2; 2],
    /// glTF TANGENT (xyz unit, w = ±1), or zero when absent.
    pub tangent: Vec4,
}

/// Per-triangle flags.
pub mod flags {
    /// Vertices carry normals.
    pub const NORMALS: u8 = 1;
    /// Vertices carry TEXCOORD_0.
    pub const UV0: u8 = 2;
    /// Vertices carry TEXCOORD_1.
    pub const UV1: u8 = 4;
    /// Vertices carry tangents (given or generated).
    pub const TANGENTS: u8 = 8;
    /// TEXCOORD_0 spans zero area on this triangle (or is absent).
    pub const UV_DEGENERATE: u8 = 16;
}

/// A triangle with its precomputed geometry.
#[derive(Clone, Copy, Debug)]
pub struct Triangle {
    /// Vertex indices, counter-clockwise seen from the front.
    pub v: [u32; 3],
    /// Material slot.
    pub material: u32,
    /// See [`flags`].
    pub flags: u8,
    /// Unit geometric normal (front side).
    pub ng: Vec3,
    /// Area in world units².
    pub area: f32,
    /// ∂P/∂u for TEXCOORD_0.
    pub dpdu: Vec3,
    /// ∂P/∂v for TEXCOORD_0.
    pub dpdv: Vec3,
}

/// A renderable scene.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// Where the scene came from (for messages).
    pub source: PathBuf,
    /// All vertices.
    pub vertices: Vec<Vertex>,
    /// All triangles, in input order (the order [`crate::accel::Accel`] reports).
    pub triangles: Vec<Triangle>,
    /// Material slots; a triangle's `material` indexes this.
    pub materials: Vec<MaterialSlot>,
    /// Texture images.
    pub images: Vec<Image>,
    /// Cameras in glTF node order.
    pub cameras: Vec<CameraDesc>,
    /// Punctual lights.
    pub lights: Vec<PunctualLight>,
    /// Messages about things skipped or approximated while loading.
    pub warnings: Vec<String>,
    /// One entry per mesh primitive added, in order (what BTF assignment checks UVs against).
    pub primitives: Vec<PrimitiveInfo>,
    /// BTF datasets named by materials' glTF `extras` (`{"btf": "dir"}`): (material slot, path as
    /// written, relative to the scene file's folder).
    pub btf_hints: Vec<(u32, String)>,
    /// Per-material BTF parameters from the materials' `extras` (`btf_tiles`, `btf_cache`, ...;
    /// DESIGN.md §9): (material slot, parameters). Only materials that set one are listed.
    pub btf_params: Vec<(u32, crate::btf_params::BtfParams)>,
    /// The shared slice-cache budget the glTF scene's `extras` set (`btf_cache`), if any: the
    /// default of `--btf-cache` for this file.
    pub btf_cache: Option<u64>,
    /// The node hierarchy and animations of an animated file (see [`crate::pose`]); `None` when
    /// the file has no animations.
    pub rig: Option<std::sync::Arc<crate::pose::Rig>>,
    /// The files read to load it (scene file, external buffers, textures) with the bytes read
    /// from each: what the memory guard scales, and what an output must never overwrite.
    pub input_files: Vec<(PathBuf, u64)>,
}

/// Where a primitive's triangles came from.
#[derive(Clone, Debug, Default)]
pub struct PrimitiveInfo {
    /// The glTF mesh name (or `#index`).
    pub mesh: String,
    /// Material slot.
    pub material: u32,
    /// Whether the primitive has TEXCOORD_0.
    pub has_uv0: bool,
    /// Its triangles: `triangles[first..first + count]`.
    pub first: u32,
    /// Number of triangles kept.
    pub count: u32,
}

impl Scene {
    /// Axis-aligned bounds of all vertices (`None` for an empty scene).
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self
            .triangles
            .iter()
            .flat_map(|t| t.v.iter())
            .map(|&i| self.vertices[i as usize].p);
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }

    /// Resolves a hit on triangle `tri` with barycentrics `bary` for a ray of unit direction `d`.
    /// Always inlined: the integrator reads a few of its fields, and out of line all of them were
    /// stored and loaded again at every hit.
    #[inline(always)]
    pub fn interaction(
        &self,
        tri: u32,
        bary: Vec2,
        t: f32,
        origin: Vec3,
        d: Vec3,
    ) -> SurfaceInteraction {
        let tr = &self.triangles[tri as usize];
        let [a, b, c] = tr.v.map(|i| &self.vertices[i as usize]);
        let w = Vec3::new(1.0 - bary.x - bary.y, bary.x, bary.y);
        let p_interp = a.p * w.x + b.p * w.y + c.p * w.z;
        let p = if p_interp.is_finite() {
            p_interp
        } else {
            origin + d * t
        };
        let wo = -d;
        let back_face = tr.ng.dot(wo) < 0.0;
        let ng = if back_face { -tr.ng } else { tr.ng };
        let ns = if tr.flags & flags::NORMALS != 0 {
            let ns = (a.n * w.x + b.n * w.y + c.n * w.z)
                .try_normalize()
                .unwrap_or(tr.ng);
            // Orient the shading normal with the geometric one on the viewer's side.
            if ns.dot(ng) < 0.0 { -ns } else { ns }
        } else {
            // The face normal oriented so is `ng` itself, bit for bit (negation is exact, and
            // tr.ng · ±tr.ng = ±|tr.ng|² = ±1 for the unit normal): no test needed.
            ng
        };
        let uv = [
            a.uv[0] * w.x + b.uv[0] * w.y + c.uv[0] * w.z,
            a.uv[1] * w.x + b.uv[1] * w.y + c.uv[1] * w.z,
        ];
        let tangent = (tr.flags & flags::TANGENTS != 0).then(|| {
            let xyz = a.tangent.truncate() * w.x
                + b.tangent.truncate() * w.y
                + c.tangent.truncate() * w.z;
            let hand = if a.tangent.w < 0.0 { -1.0 } else { 1.0 };
            xyz.normalize_or_zero().extend(hand)
        });
        let mut uv_degenerate = tr.flags & flags::UV_DEGENERATE != 0;
        // DESIGN.md §2: TANGENT wins; else dP/du, dP/dv; else an arbitrary frame.
        let frame = match tangent {
            Some(tg) => {
                // Interpolated tangent is in the front-face frame; n may have been flipped for a
                // back face, t_u and t_v stay as they are.
                let n_front = if back_face { -ns } else { ns };
                let tv = -(n_front.cross(tg.truncate())) * tg.w;
                Frame::from_tangents(ns, tg.truncate(), tv)
            }
            None if !uv_degenerate => Frame::from_tangents(ns, tr.dpdu, tr.dpdv),
            None => None,
        };
        let frame = frame.unwrap_or_else(|| {
            uv_degenerate = true;
            Frame::from_normal(ns)
        });
        SurfaceInteraction {
            p,
            t,
            wo,
            ng,
            back_face,
            uv,
            dpdu: tr.dpdu,
            dpdv: tr.dpdv,
            tangent,
            frame,
            uv_degenerate,
            triangle: tri,
            material: tr.material,
            bary,
        }
    }

    /// A position and its front normal on triangle `tri` at barycentrics `bary` (light sampling).
    pub fn point_on(&self, tri: u32, bary: Vec2) -> (Vec3, Vec3, [Vec2; 2]) {
        let tr = &self.triangles[tri as usize];
        let [a, b, c] = tr.v.map(|i| &self.vertices[i as usize]);
        let w = Vec3::new(1.0 - bary.x - bary.y, bary.x, bary.y);
        let p = a.p * w.x + b.p * w.y + c.p * w.z;
        let uv = [
            a.uv[0] * w.x + b.uv[0] * w.y + c.uv[0] * w.z,
            a.uv[1] * w.x + b.uv[1] * w.y + c.uv[1] * w.z,
        ];
        (p, tr.ng, uv)
    }
}

/// Geometry of one triangle from three positions and UVs: (unit normal, area, dP/du, dP/dv,
/// UV-degenerate).
pub fn triangle_geometry(p: [Vec3; 3], uv: Option<[Vec2; 3]>) -> (Vec3, f32, Vec3, Vec3, bool) {
    let e1 = p[1] - p[0];
    let e2 = p[2] - p[0];
    let c = e1.cross(e2);
    let area = 0.5 * c.length();
    let ng = c.normalize_or_zero();
    let Some(uv) = uv else {
        return (ng, area, Vec3::ZERO, Vec3::ZERO, true);
    };
    let d1 = uv[1] - uv[0];
    let d2 = uv[2] - uv[0];
    let det = d1.x * d2.y - d1.y * d2.x;
    let scale = d1.abs().max(d2.abs()).max_element();
    if !det.is_finite() || det.abs() <= 1e-12 * scale * scale {
        return (ng, area, Vec3::ZERO, Vec3::ZERO, true);
    }
    let inv = 1.0 / det;
    let dpdu = (e1 * d2.y - e2 * d1.y) * inv;
    let dpdv = (e2 * d1.x - e1 * d2.x) * inv;
    let degenerate =
        !(dpdu.is_finite() && dpdv.is_finite()) || dpdu.cross(dpdv).length_squared() == 0.0;
    (ng, area, dpdu, dpdv, degenerate)
}

/// Builds a [`Scene`] from meshes given in world space.
#[derive(Debug, Default)]
pub struct SceneBuilder {
    scene: Scene,
}

/// A triangle mesh in world space for [`SceneBuilder::add_mesh`].
#[derive(Clone, Debug, Default)]
pub struct MeshData {
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Normals (empty: flat shading).
    pub normals: Vec<Vec3>,
    /// TEXCOORD_0 (empty: none).
    pub uv0: Vec<Vec2>,
    /// TEXCOORD_1 (empty: none).
    pub uv1: Vec<Vec2>,
    /// Tangents (empty: none).
    pub tangents: Vec<Vec4>,
    /// Triangle vertex indices, counter-clockwise from the front.
    pub indices: Vec<[u32; 3]>,
}

impl SceneBuilder {
    /// An empty scene named after `source`.
    pub fn new(source: impl Into<PathBuf>) -> SceneBuilder {
        SceneBuilder {
            scene: Scene {
                source: source.into(),
                ..Scene::default()
            },
        }
    }

    /// Records that material slot `material` names a BTF dataset in its glTF `extras`.
    pub fn add_btf_hint(&mut self, material: u32, dir: String) {
        self.scene.btf_hints.push((material, dir));
    }

    /// Records material slot `material`'s BTF parameters from its glTF `extras`.
    pub fn add_btf_params(&mut self, material: u32, params: crate::btf_params::BtfParams) {
        self.scene.btf_params.push((material, params));
    }

    /// Adds a material slot; returns its index.
    pub fn add_material(&mut self, slot: MaterialSlot) -> u32 {
        self.scene.materials.push(slot);
        (self.scene.materials.len() - 1) as u32
    }

    /// Adds an image; returns its index.
    pub fn add_image(&mut self, image: Image) -> u32 {
        self.scene.images.push(image);
        (self.scene.images.len() - 1) as u32
    }

    /// Adds a camera.
    pub fn add_camera(&mut self, camera: CameraDesc) {
        self.scene.cameras.push(camera);
    }

    /// Adds a punctual light.
    pub fn add_light(&mut self, light: PunctualLight) {
        self.scene.lights.push(light);
    }

    /// Records a loader warning.
    pub fn warn(&mut self, message: String) {
        self.scene.warnings.push(message);
    }

    /// Number of triangles so far.
    pub fn triangle_count(&self) -> usize {
        self.scene.triangles.len()
    }

    /// Number of vertices so far.
    pub fn vertex_count(&self) -> usize {
        self.scene.vertices.len()
    }

    /// Number of cameras so far.
    pub fn camera_count(&self) -> usize {
        self.scene.cameras.len()
    }

    /// Number of punctual lights so far.
    pub fn light_count(&self) -> usize {
        self.scene.lights.len()
    }

    /// Adds a world-space mesh with one material. Attribute arrays must be empty or as long as
    /// `positions`; indices out of range and zero-area triangles are dropped (with a warning).
    pub fn add_mesh(&mut self, mesh: &MeshData, material: u32) {
        self.add_named_mesh("", mesh, material);
    }

    /// [`Self::add_mesh`] with the glTF mesh name recorded in [`Scene::primitives`].
    pub fn add_named_mesh(&mut self, name: &str, mesh: &MeshData, material: u32) {
        let first = self.scene.triangles.len() as u32;
        self.add_mesh_triangles(mesh, material);
        let n = mesh.positions.len();
        self.scene.primitives.push(PrimitiveInfo {
            mesh: name.to_string(),
            material,
            has_uv0: n > 0 && mesh.uv0.len() == n,
            first,
            count: self.scene.triangles.len() as u32 - first,
        });
    }

    fn add_mesh_triangles(&mut self, mesh: &MeshData, material: u32) {
        let first = self.scene.triangles.len();
        let n = mesh.positions.len();
        let has = |len: usize| len == n && n > 0;
        let mut f = 0u8;
        if has(mesh.normals.len()) {
            f |= flags::NORMALS;
        }
        if has(mesh.uv0.len()) {
            f |= flags::UV0;
        }
        if has(mesh.uv1.len()) {
            f |= flags::UV1;
        }
        if has(mesh.tangents.len()) {
            f |= flags::TANGENTS;
        }
        let base = self.scene.vertices.len() as u32;
        for i in 0..n {
            let normal = if f & flags::NORMALS != 0 {
                mesh.normals[i].normalize_or_zero()
            } else {
                Vec3::ZERO
            };
            let uv0 = if f & flags::UV0 != 0 {
                mesh.uv0[i]
            } else {
                Vec2::ZERO
            };
            let uv1 = if f & flags::UV1 != 0 {
                mesh.uv1[i]
            } else {
                uv0
            };
            let tangent = if f & flags::TANGENTS != 0 {
                mesh.tangents[i]
            } else {
                Vec4::ZERO
            };
            self.scene.vertices.push(Vertex {
                p: mesh.positions[i],
                n: normal,
                uv: [uv0, uv1],
                tangent,
            });
        }
        let (mut dropped_index, mut dropped_area) = (0usize, 0usize);
        for idx in &mesh.indices {
            if idx.iter().any(|&i| i as usize >= n) {
                dropped_index += 1;
                continue;
            }
            let p = idx.map(|i| mesh.positions[i as usize]);
            let uv = (f & flags::UV0 != 0).then(|| idx.map(|i| mesh.uv0[i as usize]));
            let (ng, area, dpdu, dpdv, degenerate) = triangle_geometry(p, uv);
            if area.is_nan() || area <= 0.0 || ng == Vec3::ZERO {
                dropped_area += 1;
                continue;
            }
            let mut tf = f;
            if degenerate {
                tf |= flags::UV_DEGENERATE;
            }
            self.scene.triangles.push(Triangle {
                v: idx.map(|i| base + i),
                material,
                flags: tf,
                ng,
                area,
                dpdu,
                dpdv,
            });
        }
        if dropped_index > 0 {
            self.warn(format!(
                "{dropped_index} triangles with out-of-range vertex indices skipped"
            ));
        }
        if dropped_area > 0 {
            self.warn(format!("{dropped_area} zero-area triangles skipped"));
        }
        let uv_degenerate = self.scene.triangles[first..]
            .iter()
            .filter(|t| t.flags & flags::UV0 != 0 && t.flags & flags::UV_DEGENERATE != 0)
            .count();
        if uv_degenerate > 0 {
            // A BTF (or normal map) needs the UV frame; these get an arbitrary one around the normal.
            self.warn(format!(
                "{uv_degenerate} triangles with zero-area UVs get an arbitrary texture frame \
                 (BTF azimuths are undefined there; fix the UV map)"
            ));
        }
    }

    /// The finished scene.
    pub fn build(self) -> Scene {
        self.scene
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uv_derivatives_of_an_axis_aligned_quad() {
        // u along +x, v along −y (v grows down the image, y grows up).
        let p = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
        ];
        let uv = [
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 0.0),
        ];
        let (ng, area, dpdu, dpdv, deg) = triangle_geometry(p, Some(uv));
        assert!(!deg);
        assert_eq!(ng, Vec3::Z);
        assert_eq!(area, 2.0);
        assert!((dpdu - Vec3::new(2.0, 0.0, 0.0)).length() < 1e-6);
        assert!((dpdv - Vec3::new(0.0, -2.0, 0.0)).length() < 1e-6);
        let (_, _, _, _, deg) = triangle_geometry(p, Some([Vec2::ZERO; 3]));
        assert!(deg);
    }
}
