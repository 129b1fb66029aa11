//! The node walk: each node's matrix or TRS transform composed from the root, and what the node
//! carries — meshes (see [`super::mesh`]), cameras and KHR_lights_punctual lights — placed in
//! world space, bound to the animation rig when the file is animated.

use super::ranges;
use crate::camera::{CameraDesc, Projection};
use crate::error::TracerError;
use crate::light::PunctualLight;
use crate::scene::SceneBuilder;
use glam::{Mat4, Quat, Vec3};
use std::path::Path;

/// What the walk carries from node to node, and the scene it builds.
pub(super) struct LoadCtx<'a> {
    pub(super) buffers: &'a [gltf::buffer::Data],
    pub(super) builder: SceneBuilder,
    pub(super) default_material: u32,
    pub(super) path: &'a Path,
    /// The first corruption found (NaN positions, indices out of range): loading fails with it.
    pub(super) error: Option<TracerError>,
    /// Node indices from the scene root to the node being visited.
    pub(super) node_path: Vec<u32>,
    /// Where each node's content went, for posing animation frames (animated files only).
    pub(super) rig: Option<crate::pose::RigBuilder>,
    /// Triangles instanced so far, against [`super::MAX_TRIANGLES`].
    pub(super) triangles: u64,
}

/// Node hierarchies deeper than this are cyclic or broken.
const MAX_DEPTH: usize = 256;

impl LoadCtx<'_> {
    pub(super) fn visit(&mut self, node: &gltf::Node, parent: Mat4, depth: usize) {
        if self.error.is_some() {
            return;
        }
        if depth > MAX_DEPTH {
            self.builder.warn(format!(
                "node {}: hierarchy deeper than {MAX_DEPTH}; subtree skipped",
                node.index()
            ));
            return;
        }
        let local = match node.transform() {
            gltf::scene::Transform::Matrix { matrix } => Mat4::from_cols_array_2d(&matrix),
            gltf::scene::Transform::Decomposed {
                translation,
                rotation,
                scale,
            } => Mat4::from_scale_rotation_translation(
                Vec3::from_array(scale),
                Quat::from_array(rotation).normalize(),
                Vec3::from_array(translation),
            ),
        };
        let world = parent * local;
        self.node_path.push(node.index() as u32);
        if let Some(mesh) = node.mesh() {
            let (v0, t0) = (self.builder.vertex_count(), self.builder.triangle_count());
            for prim in mesh.primitives() {
                self.add_primitive(&mesh, &prim, world);
            }
            let target = crate::pose::Target::Mesh {
                vertices: v0 as u32..self.builder.vertex_count() as u32,
                triangles: t0 as u32..self.builder.triangle_count() as u32,
            };
            self.bind(world, target);
        }
        if let Some(cam) = node.camera() {
            if let Some(message) = ranges::camera_error(&cam, &world) {
                self.fail(format!("node {}: {message}", node.index()));
                return;
            }
            let target = crate::pose::Target::Camera(self.builder.camera_count() as u32);
            self.bind(world, target);
            let projection = match cam.projection() {
                gltf::camera::Projection::Perspective(p) => Projection::Perspective {
                    yfov: p.yfov(),
                    aspect_ratio: p.aspect_ratio(),
                },
                gltf::camera::Projection::Orthographic(o) => Projection::Orthographic {
                    xmag: o.xmag(),
                    ymag: o.ymag(),
                },
            };
            let name = cam.name().or(node.name()).map(str::to_string);
            self.builder.add_camera(CameraDesc {
                name,
                projection,
                to_world: world,
            });
        }
        if let Some(light) = node.light() {
            if let Some(message) = ranges::light_error(&light) {
                self.fail(format!("node {}: {message}", node.index()));
                return;
            }
            let position = world.w_axis.truncate();
            let direction = (-world.z_axis.truncate()).normalize_or(Vec3::NEG_Z);
            let power = Vec3::from_array(light.color()) * light.intensity();
            let l = match light.kind() {
                gltf::khr_lights_punctual::Kind::Point => PunctualLight::Point {
                    position,
                    intensity: power,
                },
                gltf::khr_lights_punctual::Kind::Directional => PunctualLight::Directional {
                    direction,
                    irradiance: power,
                },
                gltf::khr_lights_punctual::Kind::Spot {
                    inner_cone_angle,
                    outer_cone_angle,
                } => PunctualLight::Spot {
                    position,
                    direction,
                    intensity: power,
                    cos_inner: inner_cone_angle.cos(),
                    cos_outer: outer_cone_angle.cos(),
                },
            };
            let target = crate::pose::Target::Light(self.builder.light_count() as u32);
            self.bind(world, target);
            self.builder.add_light(l);
        }
        for child in node.children() {
            self.visit(&child, world, depth + 1);
        }
        self.node_path.pop();
    }

    fn bind(&mut self, world: Mat4, target: crate::pose::Target) {
        if let Some(rig) = &mut self.rig {
            rig.bind(&self.node_path, world, target);
        }
    }

    pub(super) fn fail(&mut self, message: String) {
        if self.error.is_none() {
            self.error = Some(TracerError::Scene {
                path: self.path.to_path_buf(),
                message,
            });
        }
    }
}
