//! Posing an animated scene: the node hierarchy the loader flattened, kept so that a frame can
//! re-place meshes, cameras and lights.
//!
//! The loader records, for every node that carries a mesh, camera or light, the chain of node
//! indices from the scene root (a [`Binding`]) and the world matrix it used. A [`Rig`] holds those
//! bindings, every node's rest local transform, the file's [`Animation`]s and a copy of the rest
//! pose's vertices and triangles. Posing at a time evaluates the animated local transforms, composes
//! each binding's world matrix along its chain, and maps the rest pose through
//! `M = world · rest_world⁻¹`: positions by `M`, normals by its inverse transpose, tangents by its
//! linear part (handedness and winding flipped when `M` mirrors), and recomputes each triangle's
//! normal, area and dP/du, dP/dv from the moved vertices. The texture frame therefore moves with the
//! object, and a rigid motion of object, camera and lights leaves every texture-space angle the BTF
//! sees unchanged.
//!
//! Bindings whose world matrix does not change keep their data untouched; [`PoseState`] remembers
//! what is applied so a sequence only rewrites what moved and knows whether the geometry (and so the
//! BVH) changed at all.

use crate::animation::{Animation, Property};
use crate::light::PunctualLight;
use crate::scene::{Scene, Triangle, Vertex, flags, triangle_geometry};
use glam::{Mat3, Mat4, Quat, Vec3, Vec4};
use rayon::prelude::*;
use std::ops::Range;

/// A node's local transform as the file gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LocalTransform {
    /// A `matrix` (column-major).
    Matrix(Mat4),
    /// `translation`, `rotation` (unit quaternion), `scale`.
    Trs {
        /// Translation.
        translation: Vec3,
        /// Rotation.
        rotation: Quat,
        /// Scale.
        scale: Vec3,
    },
}

impl LocalTransform {
    /// The matrix, composed exactly as the loader composes it (so unanimated nodes reproduce the
    /// loaded world matrices bit for bit).
    pub fn matrix(&self) -> Mat4 {
        match *self {
            LocalTransform::Matrix(m) => m,
            LocalTransform::Trs {
                translation,
                rotation,
                scale,
            } => Mat4::from_scale_rotation_translation(scale, rotation.normalize(), translation),
        }
    }
}

/// What a binding places.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// The primitives of a node's mesh: `scene.vertices[vertices]`, `scene.triangles[triangles]`.
    Mesh {
        /// Vertex range.
        vertices: Range<u32>,
        /// Triangle range.
        triangles: Range<u32>,
    },
    /// `scene.cameras[i]`.
    Camera(u32),
    /// `scene.lights[i]`.
    Light(u32),
}

/// One instance of a node's content in the flattened scene.
#[derive(Clone, Debug)]
pub struct Binding {
    /// Node indices from the scene root down to the node itself.
    pub path: Vec<u32>,
    /// The world matrix the loader placed it with.
    pub rest_world: Mat4,
    /// What it places.
    pub target: Target,
}

/// Records bindings while the loader walks the node hierarchy.
#[derive(Debug, Default)]
pub struct RigBuilder {
    bindings: Vec<Binding>,
}

impl RigBuilder {
    /// Records that `target` was placed with `world` under the node chain `path`.
    pub fn bind(&mut self, path: &[u32], world: Mat4, target: Target) {
        let empty = matches!(&target, Target::Mesh { vertices, .. } if vertices.is_empty());
        if !empty {
            self.bindings.push(Binding {
                path: path.to_vec(),
                rest_world: world,
                target,
            });
        }
    }

    /// The finished rig over the loaded `scene`; `nodes` are every node's rest local transform in
    /// file order. Warnings (bindings that cannot move) go to `scene.warnings`.
    pub fn finish(
        self,
        nodes: Vec<LocalTransform>,
        animations: Vec<Animation>,
        scene: &mut Scene,
    ) -> Rig {
        let animated: std::collections::BTreeSet<u32> = animations
            .iter()
            .flat_map(|a| a.channels.iter().map(|c| c.node))
            .collect();
        for &n in &animated {
            if let Some(LocalTransform::Matrix(_)) = nodes.get(n as usize) {
                scene.warnings.push(format!(
                    "node {n} is animated but has a matrix transform, which glTF forbids; its \
                     matrix is decomposed into translation, rotation and scale for the animation"
                ));
            }
        }
        for b in &self.bindings {
            let moves = b.path.iter().any(|n| animated.contains(n));
            let invertible =
                b.rest_world.as_dmat4().determinant().abs() > 1e-300 && b.rest_world.is_finite();
            if moves && !invertible && matches!(b.target, Target::Mesh { .. }) {
                scene.warnings.push(format!(
                    "node {}: its mesh is animated but has a singular rest transform (scale 0?), \
                     so it cannot be posed and stays as loaded",
                    b.path.last().copied().unwrap_or(0)
                ));
            }
        }
        Rig {
            nodes,
            bindings: self.bindings,
            animations,
            rest_vertices: scene.vertices.clone(),
            rest_triangles: scene.triangles.clone(),
        }
    }
}

/// The animated scene's hierarchy, animations and rest pose.
#[derive(Clone, Debug)]
pub struct Rig {
    /// Every node's rest local transform, in file order.
    pub nodes: Vec<LocalTransform>,
    /// Every placed mesh, camera and light.
    pub bindings: Vec<Binding>,
    /// The file's animations.
    pub animations: Vec<Animation>,
    rest_vertices: Vec<Vertex>,
    rest_triangles: Vec<Triangle>,
}

/// The world matrices currently applied to a scene's bindings (start: [`PoseState::rest`]).
#[derive(Clone, Debug)]
pub struct PoseState {
    applied: Vec<Mat4>,
}

impl PoseState {
    /// The state of a freshly loaded scene.
    pub fn rest(rig: &Rig) -> PoseState {
        PoseState {
            applied: rig.bindings.iter().map(|b| b.rest_world).collect(),
        }
    }
}

/// What a pose changed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PoseChange {
    /// Triangles whose positions were rewritten (0: the BVH from the previous pose still fits).
    pub triangles: usize,
    /// Cameras moved.
    pub cameras: usize,
    /// Lights moved.
    pub lights: usize,
}

impl Rig {
    /// Every node's local matrix at `time` seconds with `animations` applied (later animations
    /// win where two drive the same property).
    pub fn local_matrices(&self, animations: &[&Animation], time: f32) -> Vec<Mat4> {
        let mut trs: Vec<Option<(Vec3, Quat, Vec3)>> = vec![None; self.nodes.len()];
        for a in animations {
            for c in &a.channels {
                let Some(rest) = self.nodes.get(c.node as usize) else {
                    continue;
                };
                let slot = trs[c.node as usize].get_or_insert_with(|| match *rest {
                    LocalTransform::Trs {
                        translation,
                        rotation,
                        scale,
                    } => (translation, rotation, scale),
                    LocalTransform::Matrix(m) => {
                        let (s, r, t) = m.to_scale_rotation_translation();
                        (t, r, s)
                    }
                });
                let v = c.sample(time);
                match c.property {
                    Property::Translation => slot.0 = v.truncate(),
                    Property::Rotation => slot.1 = Quat::from_vec4(v),
                    Property::Scale => slot.2 = v.truncate(),
                }
            }
        }
        self.nodes
            .iter()
            .zip(trs)
            .map(|(rest, anim)| match anim {
                None => rest.matrix(),
                Some((translation, rotation, scale)) => LocalTransform::Trs {
                    translation,
                    rotation,
                    scale,
                }
                .matrix(),
            })
            .collect()
    }

    /// The world matrix of `binding` given every node's local matrix.
    pub fn world(&self, binding: &Binding, locals: &[Mat4]) -> Mat4 {
        // The loader's order: IDENTITY · root · … · node.
        binding.path.iter().fold(Mat4::IDENTITY, |w, &n| {
            w * locals.get(n as usize).copied().unwrap_or(Mat4::IDENTITY)
        })
    }

    /// Poses `scene` (loaded with this rig) at `time` seconds with `animations` playing.
    pub fn pose(
        &self,
        scene: &mut Scene,
        animations: &[&Animation],
        time: f32,
        state: &mut PoseState,
    ) -> PoseChange {
        let locals = self.local_matrices(animations, time);
        let mut change = PoseChange::default();
        for (i, b) in self.bindings.iter().enumerate() {
            let world = self.world(b, &locals);
            if !world.is_finite() || world == state.applied[i] {
                continue;
            }
            match &b.target {
                Target::Camera(c) => {
                    if let Some(cam) = scene.cameras.get_mut(*c as usize) {
                        cam.to_world = world;
                        change.cameras += 1;
                    }
                }
                Target::Light(l) => {
                    if let Some(light) = scene.lights.get_mut(*l as usize) {
                        place_light(light, world);
                        change.lights += 1;
                    }
                }
                Target::Mesh {
                    vertices,
                    triangles,
                } => {
                    let rest = b.rest_world.as_dmat4();
                    if rest.determinant().abs() <= 1e-300 {
                        continue;
                    }
                    if world == b.rest_world {
                        self.restore(scene, vertices, triangles);
                    } else {
                        let m = (world.as_dmat4() * rest.inverse()).as_mat4();
                        self.transform(scene, vertices, triangles, m);
                    }
                    change.triangles += triangles.len();
                }
            }
            state.applied[i] = world;
        }
        change
    }

    fn restore(&self, scene: &mut Scene, v: &Range<u32>, t: &Range<u32>) {
        let (v, t) = (range(v), range(t));
        scene.vertices[v.clone()].copy_from_slice(&self.rest_vertices[v]);
        scene.triangles[t.clone()].copy_from_slice(&self.rest_triangles[t]);
    }

    fn transform(&self, scene: &mut Scene, v: &Range<u32>, t: &Range<u32>, m: Mat4) {
        let m3 = Mat3::from_mat4(m);
        let det = m3.determinant();
        let normal_m = m3.inverse().transpose();
        let hand = if det < 0.0 { -1.0 } else { 1.0 };
        let (v, t) = (range(v), range(t));
        scene.vertices[v.clone()]
            .par_iter_mut()
            .zip(&self.rest_vertices[v])
            .for_each(|(out, r)| {
                out.p = m.transform_point3(r.p);
                out.n = (normal_m * r.n).normalize_or_zero();
                out.tangent = if r.tangent == Vec4::ZERO {
                    Vec4::ZERO
                } else {
                    (m3 * r.tangent.truncate())
                        .normalize_or_zero()
                        .extend(r.tangent.w * hand)
                };
            });
        let vertices = &scene.vertices;
        scene.triangles[t.clone()]
            .par_iter_mut()
            .zip(&self.rest_triangles[t])
            .for_each(|(out, r)| {
                let mut idx = r.v;
                if det < 0.0 {
                    // A mirroring motion turns counter-clockwise into clockwise: keep the front.
                    idx.swap(1, 2);
                }
                let p = idx.map(|i| vertices[i as usize].p);
                let uv =
                    (r.flags & flags::UV0 != 0).then(|| idx.map(|i| vertices[i as usize].uv[0]));
                let (ng, area, dpdu, dpdv, degenerate) = triangle_geometry(p, uv);
                let mut f = r.flags & !flags::UV_DEGENERATE;
                if degenerate {
                    f |= flags::UV_DEGENERATE;
                }
                *out = Triangle {
                    v: idx,
                    material: r.material,
                    flags: f,
                    ng,
                    area,
                    dpdu,
                    dpdv,
                };
            });
    }
}

fn range(r: &Range<u32>) -> Range<usize> {
    r.start as usize..r.end as usize
}

/// Moves a punctual light to a node's world matrix: position from its origin, direction its −Z.
pub fn place_light(light: &mut PunctualLight, world: Mat4) {
    let p = world.w_axis.truncate();
    let d = (-world.z_axis.truncate()).normalize_or(Vec3::NEG_Z);
    match light {
        PunctualLight::Point { position, .. } => *position = p,
        PunctualLight::Spot {
            position,
            direction,
            ..
        } => {
            *position = p;
            *direction = d;
        }
        PunctualLight::Directional { direction, .. } => *direction = d,
    }
}

/// Every node's rest local transform in file order.
pub fn rest_nodes(doc: &gltf::Document) -> Vec<LocalTransform> {
    doc.nodes()
        .map(|n| match n.transform() {
            gltf::scene::Transform::Matrix { matrix } => {
                LocalTransform::Matrix(Mat4::from_cols_array_2d(&matrix))
            }
            gltf::scene::Transform::Decomposed {
                translation,
                rotation,
                scale,
            } => LocalTransform::Trs {
                translation: Vec3::from_array(translation),
                rotation: Quat::from_array(rotation),
                scale: Vec3::from_array(scale),
            },
        })
        .collect()
}
