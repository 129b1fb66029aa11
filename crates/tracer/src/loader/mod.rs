//! glTF 2.0 loading (`.gltf` with external or data-URI buffers, `.glb`) into a flat world-space
//! [`Scene`].
//!
//! The whole node hierarchy of the default scene is walked with matrix or TRS transforms;
//! positions go through the world matrix, normals through its inverse transpose, tangents through
//! the matrix (handedness flipped with the winding when the determinant is negative). Triangle
//! lists, strips and fans are loaded; points and lines are skipped with a warning. Missing normals
//! give flat shading (glTF asks for flat normals). A normal-mapped primitive without TANGENT gets
//! MikkTSpace tangents, as the specification asks.
//! KHR_materials_specular is honoured for its factors when a file uses it (not when it requires
//! it: the gltf crate refuses required extensions it does not know).
//!
//! Files, in the order a load runs: [`workarounds`] (inputs the gltf crate would panic on or
//! misread), [`import`] (buffers and images read within the sizes the file states),
//! [`textures`] (images decoded, texture references), [`materials`] (glTF materials and the BTF
//! settings in `extras`), [`node_graph`] (the nodes form trees), [`nodes`] (the node walk,
//! transforms, cameras, lights), [`mesh`] (primitives and their attributes), [`tangents`]
//! (MikkTSpace tangents for normal maps without TANGENT); [`ranges`] checks physical parameters (camera,
//! light, material values) against the ranges the specification gives them.

pub mod import;
mod materials;
mod mesh;
pub mod node_graph;
mod nodes;
pub mod ranges;
mod tangents;
#[cfg(test)]
mod tests;
mod textures;
pub(crate) mod workarounds;

pub use mesh::MAX_TRIANGLES;

use crate::error::{Result, TracerError};
use crate::material::{Material, MaterialSlot, PbrMaterial};
use crate::scene::{Scene, SceneBuilder};
use glam::Mat4;
use nodes::LoadCtx;
use std::path::Path;

/// Extensions this loader implements; a file that *requires* any other one is refused.
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_texture_transform",
];

/// Loads a `.gltf` or `.glb` file.
pub fn load_gltf(path: &Path) -> Result<Scene> {
    let bytes = fileio::read_limited(path, "scene", import::MAX_SCENE_BYTES)?;
    let base = path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| ".".into());
    load_document(&bytes, path, Some(&base))
}

/// Loads a `.gltf` or `.glb` file held in memory; `name` only names it in errors and in
/// [`Scene::source`]. Only embedded data (GLB binary chunk, data URIs) is read: a buffer or image
/// referring to an external file is an error, so untrusted bytes never reach the file system.
pub fn load_gltf_slice(bytes: &[u8], name: &Path) -> Result<Scene> {
    load_document(bytes, name, None)
}

/// The shared loader: `base` is the folder external URIs resolve against (`None`: refuse them).
fn load_document(bytes: &[u8], path: &Path, base: Option<&Path>) -> Result<Scene> {
    let gltf_err = |message: String| TracerError::Gltf {
        path: path.to_path_buf(),
        message,
    };
    let check_required = |doc: &gltf::Document| -> Result<()> {
        for ext in doc.extensions_required() {
            if !SUPPORTED_EXTENSIONS.contains(&ext) {
                return Err(TracerError::UnsupportedExtension {
                    path: path.to_path_buf(),
                    extension: ext.to_string(),
                    supported: SUPPORTED_EXTENSIONS.join(", "),
                });
            }
        }
        Ok(())
    };
    if let Some(message) =
        workarounds::glb_length_error(bytes).or_else(|| workarounds::attribute_index_error(bytes))
    {
        return Err(gltf_err(message));
    }
    let gltf = match gltf::Gltf::from_slice(bytes) {
        Ok(g) => g,
        Err(e) => {
            // The gltf crate fails validation on unknown required extensions without saying which
            // one in a useful way: re-parse leniently to name it.
            if let Ok(g) = gltf::Gltf::from_slice_without_validation(bytes) {
                check_required(&g.document)?;
            }
            return Err(gltf_err(e.to_string()));
        }
    };
    check_required(&gltf.document)?;
    let doc = gltf.document;
    let (buffers, buffer_files) = import::import_buffers(&doc, base, gltf.blob, path)?;
    let (images, image_files) = textures::load_images(&doc, base, &buffers, path)?;
    let mut animation_warnings = Vec::new();
    let animations =
        crate::animation::read_animations(&doc, &buffers, path, &mut animation_warnings)?;

    let mut b = SceneBuilder::new(path);
    for img in images {
        b.add_image(img);
    }
    for m in doc.materials() {
        if let Some(message) = ranges::material_error(&m) {
            return Err(TracerError::Scene {
                path: path.to_path_buf(),
                message,
            });
        }
        let (hint, params) = materials::btf_hint(&m, path)?;
        let slot = b.add_material(materials::convert_material(m));
        if let Some(dir) = hint {
            b.add_btf_hint(slot, dir);
        }
        if !params.is_empty() {
            b.add_btf_params(slot, params);
        }
    }
    // The glTF default material, for primitives without one.
    let default_material = b.add_material(MaterialSlot {
        name: None,
        double_sided: false,
        material: Material::Pbr(PbrMaterial::default()),
    });

    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| TracerError::Scene {
            path: path.to_path_buf(),
            message: "the file has no scene to render; add a scene with nodes".into(),
        })?;
    let shared_budget = materials::scene_btf_cache(&scene, path)?;
    node_graph::check_node_graph(&doc, &scene, path)?;
    let mut ctx = LoadCtx {
        buffers: &buffers,
        builder: b,
        default_material,
        path,
        error: None,
        node_path: Vec::new(),
        rig: (!animations.is_empty()).then(crate::pose::RigBuilder::default),
        triangles: 0,
    };
    for node in scene.nodes() {
        ctx.visit(&node, Mat4::IDENTITY, 0);
    }
    if let Some(e) = ctx.error {
        return Err(e);
    }
    let rig = ctx.rig.take();
    let mut scene = ctx.builder.build();
    scene.btf_cache = shared_budget;
    if base.is_some() {
        scene
            .input_files
            .push((path.to_path_buf(), bytes.len() as u64));
    }
    scene.input_files.extend(buffer_files);
    scene.input_files.extend(image_files);
    scene.warnings.append(&mut animation_warnings);
    if let Some(rig) = rig {
        let rig = rig.finish(crate::pose::rest_nodes(&doc), animations, &mut scene);
        scene.rig = Some(std::sync::Arc::new(rig));
    }
    if doc.skins().next().is_some() {
        scene
            .warnings
            .push("skins are ignored (meshes are rendered unskinned)".into());
    }
    // Default weights (`mesh.weights`) would deform a mesh even without an animation: say so.
    let morphed = doc
        .meshes()
        .filter(|m| m.primitives().any(|p| p.morph_targets().next().is_some()))
        .count();
    if morphed > 0 {
        scene.warnings.push(format!(
            "morph targets of {morphed} mesh(es) are ignored (rendered in their base shape, whatever \
             the weights)"
        ));
    }
    for m in doc.materials() {
        if m.alpha_mode() != gltf::material::AlphaMode::Opaque {
            scene.warnings.push(format!(
                "material {}: alpha mode {:?} is rendered opaque",
                m.name().unwrap_or("unnamed"),
                m.alpha_mode()
            ));
        }
    }
    Ok(scene)
}
