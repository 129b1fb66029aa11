//! Meshes and their attributes: a primitive's triangles (lists, strips and fans; points and lines
//! are skipped with a warning), positions through the world matrix, normals through its inverse
//! transpose, tangents through the matrix with the handedness flipped with the winding when the
//! determinant is negative, both UV sets; MikkTSpace tangents for normal maps without TANGENT.

use super::nodes::LoadCtx;
use super::tangents::mikktspace_tangents;
use super::workarounds::{accessor_layout_error, accessor_type_error};
use crate::scene::MeshData;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use gltf::mesh::Mode;

/// The most triangles a scene may instance (about 13 GiB of geometry and BVH at ~200 bytes
/// each): a file of a few kilobytes can place one big mesh under many nodes, and is refused
/// before the geometry is built rather than after memory runs out.
pub const MAX_TRIANGLES: u64 = 1 << 26;

impl LoadCtx<'_> {
    /// Adds one primitive of `mesh`, placed by `world`, to the scene being built.
    pub(super) fn add_primitive(&mut self, mesh: &gltf::Mesh, prim: &gltf::Primitive, world: Mat4) {
        let mesh_name = mesh
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("#{}", mesh.index()));
        let mode = prim.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            self.builder.warn(format!(
                "mesh {mesh_name}: primitive of mode {mode:?} skipped (only triangles render)"
            ));
            return;
        }
        // Refuse what the gltf reader would misread or panic on before it reads (workarounds.rs).
        if let Some(message) = accessor_type_error(prim) {
            self.fail(format!(
                "mesh {mesh_name}: {message}; the file is corrupt: re-export it"
            ));
            return;
        }
        let buffer_len = |b: gltf::Buffer| self.buffers.get(b.index()).map_or(0, |d| d.0.len());
        if let Some(message) = prim
            .attributes()
            .map(|(_, a)| a)
            .chain(prim.indices())
            .find_map(|a| accessor_layout_error(&a, &buffer_len))
        {
            self.fail(format!(
                "mesh {mesh_name}: {message}; the file is corrupt: re-export it"
            ));
            return;
        }
        let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
        let Some(positions) = reader.read_positions() else {
            self.builder.warn(format!(
                "mesh {mesh_name}: primitive without POSITION skipped"
            ));
            return;
        };
        let positions: Vec<Vec3> = positions.map(Vec3::from_array).collect();
        let n = positions.len();
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            self.fail(format!(
                "mesh {mesh_name}: POSITION (accessor {}) holds a non-finite value {:?} at vertex {i}; \
                 the file is corrupt: re-export the mesh",
                prim.get(&gltf::Semantic::Positions).map(|a| a.index()).unwrap_or(0),
                positions[i]
            ));
            return;
        }
        let flat: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        if let Some(&bad) = flat.iter().find(|&&i| i as usize >= n) {
            self.fail(format!(
                "mesh {mesh_name}: index accessor {} refers to vertex {bad}, but the primitive has {n} vertices; \
                 the file is corrupt: re-export the mesh",
                prim.indices().map(|a| a.index()).unwrap_or(0)
            ));
            return;
        }
        let mut tris: Vec<[u32; 3]> = match mode {
            Mode::Triangles => flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            Mode::TriangleStrip => (2..flat.len())
                .map(|i| {
                    if i % 2 == 0 {
                        [flat[i - 2], flat[i - 1], flat[i]]
                    } else {
                        [flat[i - 1], flat[i - 2], flat[i]]
                    }
                })
                .collect(),
            _ => (2..flat.len())
                .map(|i| [flat[0], flat[i - 1], flat[i]])
                .collect(),
        };
        self.triangles += tris.len() as u64;
        if self.triangles > MAX_TRIANGLES {
            self.fail(format!(
                "mesh {mesh_name}: the scene instances more than {MAX_TRIANGLES} triangles (its nodes \
                 place meshes {} triangles so far); simplify the scene or split it",
                self.triangles
            ));
            return;
        }
        let file_normals: Vec<Vec3> = reader
            .read_normals()
            .map(|it| it.map(Vec3::from_array).collect())
            .unwrap_or_default();
        let uv0: Vec<Vec2> = reader
            .read_tex_coords(0)
            .map(|t| t.into_f32().map(Vec2::from_array).collect())
            .unwrap_or_default();
        let uv1: Vec<Vec2> = reader
            .read_tex_coords(1)
            .map(|t| t.into_f32().map(Vec2::from_array).collect())
            .unwrap_or_default();
        // TANGENT as the file gives it or, for a normal map without it, as MikkTSpace makes it from
        // the file's positions, normals, UVs and winding; either is then placed by the node.
        let mut file_tangents: Vec<Vec4> = reader
            .read_tangents()
            .map(|it| it.map(Vec4::from_array).collect())
            .unwrap_or_default();
        if file_tangents.is_empty()
            && let Some(nt) = prim.material().normal_texture()
        {
            let uvs = if nt.tex_coord() == 0 { &uv0 } else { &uv1 };
            if uvs.len() == n && file_normals.len() == n {
                file_tangents = mikktspace_tangents(&positions, &file_normals, uvs, &tris);
            }
        }
        let m3 = Mat3::from_mat4(world);
        let det = m3.determinant();
        let normal_m = if det.abs() > 1e-30 {
            m3.inverse().transpose()
        } else {
            m3
        };
        if det < 0.0 {
            // A mirroring transform turns counter-clockwise into clockwise: restore the front face.
            for t in tris.iter_mut() {
                t.swap(1, 2);
            }
        }
        let world_p: Vec<Vec3> = positions
            .iter()
            .map(|&p| world.transform_point3(p))
            .collect();
        let normals: Vec<Vec3> = file_normals
            .iter()
            .map(|&v| (normal_m * v).normalize_or_zero())
            .collect();
        let hand = if det < 0.0 { -1.0 } else { 1.0 };
        let tangents: Vec<Vec4> = file_tangents
            .iter()
            .map(|t| {
                let xyz = (m3 * t.truncate()).normalize_or_zero();
                xyz.extend(if t.w < 0.0 { -hand } else { hand })
            })
            .collect();
        let material = prim
            .material()
            .index()
            .map(|i| i as u32)
            .unwrap_or(self.default_material);
        let data = MeshData {
            positions: world_p,
            normals,
            uv0,
            uv1,
            tangents,
            indices: tris,
        };
        self.builder.add_named_mesh(&mesh_name, &data, material);
    }
}
