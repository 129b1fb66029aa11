//! Helpers shared by the integration tests.
#![allow(dead_code)]

use glam::{Vec2, Vec3};
use std::path::PathBuf;
use tracer::scene::MeshData;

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
