//! Helpers shared by the integration tests.
#![allow(dead_code)]

use glam::{Mat4, Vec2, Vec3, Vec4};
use std::path::PathBuf;
use tracer::camera::{CameraDesc, Projection};
use tracer::material::{Material, MaterialSlot};
use tracer::scene::{MeshData, SceneBuilder};

/// The workspace root (two levels above this crate).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A UV sphere with `seg` segments around and `rings` rings, flat-shaded (no normals), with
/// UVs (u around, v from the north pole down).
pub fn uv_sphere(center: Vec3, radius: f32, seg: u32, rings: u32) -> MeshData {
    let mut m = MeshData::default();
    for r in 0..=rings {
        let v = r as f32 / rings as f32;
        let theta = std::f32::consts::PI * v;
        for s in 0..=seg {
            let u = s as f32 / seg as f32;
            let phi = 2.0 * std::f32::consts::PI * u;
            let d = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                -theta.sin() * phi.sin(),
            );
            m.positions.push(center + d * radius);
            m.uv0.push(Vec2::new(u, v));
        }
    }
    let row = seg + 1;
    for r in 0..rings {
        for s in 0..seg {
            let a = r * row + s;
            let b = a + row;
            // Counter-clockwise seen from outside.
            if r != 0 {
                m.indices.push([a, b, a + 1]);
            }
            if r != rings - 1 {
                m.indices.push([a + 1, b, b + 1]);
            }
        }
    }
    m
}

/// A Lambertian square of side 8 in the plane y = 0 (normal +Y), seen straight down by an
/// orthographic camera at y = 5 whose image covers x, z ∈ [−2, 2] (camera x = world x, image rows
/// growing with z): the set-up of the closed-form plane tests. Add lights, then `build`.
pub fn lambert_plane_from_above(name: &str, albedo: f32) -> SceneBuilder {
    let mut b = SceneBuilder::new(name);
    let m = b.add_material(MaterialSlot {
        name: None,
        double_sided: false,
        material: Material::Lambert {
            albedo: Vec3::splat(albedo),
            emission: Vec3::ZERO,
        },
    });
    let s = 4.0;
    b.add_mesh(
        &MeshData {
            positions: vec![
                Vec3::new(-s, 0.0, -s),
                Vec3::new(s, 0.0, -s),
                Vec3::new(s, 0.0, s),
                Vec3::new(-s, 0.0, s),
            ],
            normals: vec![Vec3::Y; 4],
            uv0: vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
            indices: vec![[0, 2, 1], [0, 3, 2]],
            ..MeshData::default()
        },
        m,
    );
    let to_world = Mat4::from_cols(Vec4::X, Vec4::NEG_Z, Vec4::Y, Vec4::new(0.0, 5.0, 0.0, 1.0));
    b.add_camera(CameraDesc {
        name: None,
        projection: Projection::Orthographic {
            xmag: 2.0,
            ymag: 2.0,
        },
        to_world,
    });
    b
}
