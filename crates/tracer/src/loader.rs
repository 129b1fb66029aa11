//! glTF 2.0 loading (`.gltf` with external or data-URI buffers, `.glb`) into a flat world-space
//! [`Scene`].
//!
//! The whole node hierarchy of the default scene is walked with matrix or TRS transforms;
//! positions go through the world matrix, normals through its inverse transpose, tangents through
//! the matrix (handedness flipped with the winding when the determinant is negative). Triangle
//! lists, strips and fans are loaded; points and lines are skipped with a warning. Missing normals
//! give flat shading (glTF asks for flat normals). A normal-mapped primitive without TANGENT gets
//! per-vertex tangents accumulated from its triangles' dP/du (not MikkTSpace; see the warning).
//! KHR_materials_specular is honoured for its factors when a file uses it (not when it requires
//! it: the gltf crate refuses required extensions it does not know).

use crate::btf_params::BtfParams;
use crate::camera::{CameraDesc, Projection};
use crate::error::{Result, TracerError};
use crate::light::PunctualLight;
use crate::material::{Material, MaterialSlot, PbrMaterial};
use crate::scene::{MeshData, Scene, SceneBuilder, triangle_geometry};
use crate::texture::{Image, TextureRef, TextureTransform, Wrap};
use glam::{Mat3, Mat4, Quat, Vec2, Vec3, Vec4};
use gltf::mesh::Mode;
use rayon::prelude::*;
use std::path::Path;

/// Extensions this loader implements; a file that *requires* any other one is refused.
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_texture_transform",
];

/// Loads a `.gltf` or `.glb` file.
pub fn load_gltf(path: &Path) -> Result<Scene> {
    let bytes = fileio::read_limited(path, "scene", crate::gltf_import::MAX_SCENE_BYTES)?;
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
    // gltf 1.4.1 subtracts the 12-byte header from the declared GLB length unchecked (an
    // overflow panic with debug assertions, found by the `scene` fuzz target): refuse it first.
    if let Some(&[a, b, c, d]) = bytes.get(8..12).filter(|_| bytes.starts_with(b"glTF")) {
        let length = u32::from_le_bytes([a, b, c, d]);
        if length < 12 {
            return Err(gltf_err(format!(
                "the GLB header declares a total length of {length} bytes, less than the header \
                 itself; the file is corrupt: re-export it"
            )));
        }
    }
    // gltf-json 1.4.1 validation indexes the POSITION accessor before checking the index exists
    // (a panic found by the `scene` fuzz target): check attribute indices on the raw document.
    if let Ok(raw) = gltf::Gltf::from_slice_without_validation(bytes) {
        let json = raw.document.as_json();
        for (m, mesh) in json.meshes.iter().enumerate() {
            for (p, prim) in mesh.primitives.iter().enumerate() {
                if let Some(a) = prim
                    .attributes
                    .values()
                    .find(|a| a.value() >= json.accessors.len())
                {
                    return Err(gltf_err(format!(
                        "mesh {m} primitive {p} uses accessor {}, but the file has {} accessors; \
                         the file is corrupt: re-export it",
                        a.value(),
                        json.accessors.len()
                    )));
                }
            }
        }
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
    let (buffers, buffer_files) = crate::gltf_import::import_buffers(&doc, base, gltf.blob, path)?;
    let (images, image_files) = load_images(&doc, base, &buffers, path)?;
    let mut animation_warnings = Vec::new();
    let animations =
        crate::animation::read_animations(&doc, &buffers, path, &mut animation_warnings)?;

    let mut b = SceneBuilder::new(path);
    for img in images {
        b.add_image(img);
    }
    for m in doc.materials() {
        if let Some(message) = crate::gltf_checks::material_error(&m) {
            return Err(TracerError::Scene {
                path: path.to_path_buf(),
                message,
            });
        }
        let (hint, params) = btf_hint(&m, path)?;
        let slot = b.add_material(convert_material(m));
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
    let shared_budget = scene_btf_cache(&scene, path)?;
    crate::node_graph::check_node_graph(&doc, &scene, path)?;
    let mut ctx = LoadCtx {
        buffers: &buffers,
        builder: b,
        default_material,
        doc: &doc,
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

/// Decodes every image of the document in parallel: the images and the files read, with their
/// sizes.
fn load_images(
    doc: &gltf::Document,
    base: Option<&Path>,
    buffers: &[gltf::buffer::Data],
    path: &Path,
) -> Result<(Vec<Image>, Vec<crate::gltf_import::InputFile>)> {
    // gltf 1.4.1 `Image::source` unwraps a missing mimeType (bufferView images) or uri (found by
    // the `scene` fuzz target): the spec requires them, so refuse the file before asking.
    for (i, img) in doc.as_json().images.iter().enumerate() {
        let problem = match (&img.buffer_view, &img.mime_type, &img.uri) {
            (Some(_), None, _) => "has a bufferView but no mimeType (image/png or image/jpeg)",
            (None, _, None) => "has neither a uri nor a bufferView",
            _ => continue,
        };
        return Err(TracerError::Image {
            path: path.to_path_buf(),
            message: format!("image {i} {problem}; the file is invalid: re-export it"),
        });
    }
    let sources: Vec<gltf::Image> = doc.images().collect();
    let loaded: Vec<(Image, Option<(std::path::PathBuf, u64)>)> = sources
        .par_iter()
        .map(|img| {
            // gltf 1.4.1 slices the buffer unchecked for bufferView images (found by the `scene`
            // fuzz target): check the view lies inside the data that was actually loaded.
            if let gltf::image::Source::View { view, .. } = img.source() {
                let have = buffers.get(view.buffer().index()).map_or(0, |b| b.0.len());
                let end = view.offset().checked_add(view.length());
                if end.is_none_or(|e| e > have) {
                    return Err(TracerError::Image {
                        path: path.to_path_buf(),
                        message: format!(
                            "image {} lies in bufferView {} at bytes {}..{}, past the end of its {have}-byte buffer; \
                             the file is corrupt: re-export it",
                            img.index(),
                            view.index(),
                            view.offset(),
                            view.offset().saturating_add(view.length())
                        ),
                    });
                }
            }
            let (bytes, file) = crate::gltf_import::image_bytes(img, base, buffers, path)?;
            let name = format!("image {} ({})", img.index(), img.name().unwrap_or("unnamed"));
            let image = crate::gltf_import::decode_texture(&bytes, &name, path)?;
            Ok((image, file.map(|f| (f, bytes.len() as u64))))
        })
        .collect::<Result<_>>()?;
    let mut files = Vec::new();
    let mut images = Vec::new();
    for (image, file) in loaded {
        images.push(image);
        files.extend(file);
    }
    Ok((images, files))
}

fn wrap(m: gltf::texture::WrappingMode) -> Wrap {
    match m {
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
    }
}

/// KHR_texture_transform from the raw extension JSON (the crate exposes it on `Info` but not on
/// normal textures), with the texCoord override it may carry.
fn texture_transform(ext: Option<&serde_json::Value>) -> (Option<TextureTransform>, Option<u32>) {
    let Some(v) = ext else { return (None, None) };
    let pair = |key: &str, default: Vec2| {
        v.get(key)
            .and_then(|a| a.as_array())
            .and_then(|a| {
                Some(Vec2::new(
                    a.first()?.as_f64()? as f32,
                    a.get(1)?.as_f64()? as f32,
                ))
            })
            .unwrap_or(default)
    };
    let t = TextureTransform {
        offset: pair("offset", Vec2::ZERO),
        rotation: v.get("rotation").and_then(|r| r.as_f64()).unwrap_or(0.0) as f32,
        scale: pair("scale", Vec2::ONE),
    };
    let tex_coord = v.get("texCoord").and_then(|t| t.as_u64()).map(|t| t as u32);
    (Some(t), tex_coord)
}

fn texture_ref(
    texture: gltf::Texture,
    tex_coord: u32,
    ext: Option<&serde_json::Value>,
    srgb: bool,
) -> Option<TextureRef> {
    let sampler = texture.sampler();
    let (transform, tc) = texture_transform(ext);
    let image = texture.source().index() as u32;
    Some(TextureRef {
        image,
        wrap: [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
        tex_coord: tc.unwrap_or(tex_coord),
        transform,
        srgb,
        bilinear: !matches!(
            sampler.mag_filter(),
            Some(gltf::texture::MagFilter::Nearest)
        ),
    })
}

fn info_ref(info: gltf::texture::Info, srgb: bool) -> Option<TextureRef> {
    let ext = info.extension_value("KHR_texture_transform").cloned();
    texture_ref(info.texture(), info.tex_coord(), ext.as_ref(), srgb)
}

/// The BTF dataset a material names in its `extras` (`{"btf": "relative/dir"}`), if any, and its
/// BTF parameters there (`btf_tiles`, ...; DESIGN.md §9).
fn btf_hint(m: &gltf::Material, path: &Path) -> Result<(Option<String>, BtfParams)> {
    let Some(raw) = m.extras() else {
        return Ok((None, BtfParams::default()));
    };
    let name = m.name().unwrap_or("unnamed");
    let err = |message: String| TracerError::Scene {
        path: path.to_path_buf(),
        message,
    };
    let value: serde_json::Value = serde_json::from_str(raw.get())
        .map_err(|e| err(format!("material {name}: unreadable extras: {e}")))?;
    let Some(map) = value.as_object() else {
        return Ok((None, BtfParams::default()));
    };
    let params = BtfParams::from_extras(map).map_err(|e| {
        err(format!(
            "material {name}: {e} (fix it in the material's extras; in Blender, the material's BTF panel)"
        ))
    })?;
    match map.get("btf") {
        None => Ok((None, params)),
        Some(serde_json::Value::String(s)) => Ok((Some(s.clone()), params)),
        Some(other) => Err(err(format!(
            "material {name}: extras.btf is {other}, expected a dataset path string such as \"btf/wood\""
        ))),
    }
}

/// The slice-cache budget a glTF scene's `extras` give the datasets whose materials set none
/// (`{"btf_cache": "512M"}`, DESIGN.md §9).
fn scene_btf_cache(scene: &gltf::Scene, path: &Path) -> Result<Option<u64>> {
    let err = |message: String| TracerError::Scene {
        path: path.to_path_buf(),
        message,
    };
    let Some(raw) = scene.extras() else {
        return Ok(None);
    };
    let value: serde_json::Value = serde_json::from_str(raw.get())
        .map_err(|e| err(format!("scene extras are unreadable: {e}")))?;
    let Some(v) = value.get("btf_cache") else {
        return Ok(None);
    };
    let bytes = match v {
        serde_json::Value::String(s) => crate::btf_params::parse_bytes(s).ok(),
        serde_json::Value::Number(n) => n.as_u64(),
        _ => None,
    };
    match bytes {
        Some(b) if b > 0 => Ok(Some(b)),
        _ => Err(err(format!(
            "the scene's extras.btf_cache is {v}, expected a budget such as \"512M\" or 536870912"
        ))),
    }
}

fn convert_material(m: gltf::Material) -> MaterialSlot {
    let pbr = m.pbr_metallic_roughness();
    let strength = m.emissive_strength().unwrap_or(1.0);
    let normal_texture = m.normal_texture().and_then(|n| {
        let ext = n.extension_value("KHR_texture_transform").cloned();
        texture_ref(n.texture(), n.tex_coord(), ext.as_ref(), false).map(|t| (t, n.scale()))
    });
    let material = PbrMaterial {
        base_color: Vec4::from_array(pbr.base_color_factor()),
        base_color_texture: pbr.base_color_texture().and_then(|i| info_ref(i, true)),
        metallic: pbr.metallic_factor(),
        roughness: pbr.roughness_factor(),
        metallic_roughness_texture: pbr
            .metallic_roughness_texture()
            .and_then(|i| info_ref(i, false)),
        normal_texture,
        emissive: Vec3::from_array(m.emissive_factor()) * strength,
        emissive_texture: m.emissive_texture().and_then(|i| info_ref(i, true)),
        specular: 1.0,
        specular_color: Vec3::ONE,
    };
    let mut material = material;
    // KHR_materials_specular factors (its textures are not supported), read from the raw JSON.
    if let Some(ext) = m.extension_value("KHR_materials_specular") {
        if let Some(f) = ext.get("specularFactor").and_then(|v| v.as_f64()) {
            material.specular = f as f32;
        }
        if let Some(c) = ext.get("specularColorFactor").and_then(|v| v.as_array()) {
            let c: Vec<f32> = c
                .iter()
                .filter_map(|x| x.as_f64())
                .map(|x| x as f32)
                .collect();
            if c.len() == 3 {
                material.specular_color = Vec3::new(c[0], c[1], c[2]);
            }
        }
    }
    MaterialSlot {
        name: m.name().map(str::to_string),
        double_sided: m.double_sided(),
        material: Material::Pbr(material),
    }
}

struct LoadCtx<'a> {
    buffers: &'a [gltf::buffer::Data],
    builder: SceneBuilder,
    default_material: u32,
    doc: &'a gltf::Document,
    path: &'a Path,
    /// The first corruption found (NaN positions, indices out of range): loading fails with it.
    error: Option<TracerError>,
    /// Node indices from the scene root to the node being visited.
    node_path: Vec<u32>,
    /// Where each node's content went, for posing animation frames (animated files only).
    rig: Option<crate::pose::RigBuilder>,
    /// Triangles instanced so far, against [`MAX_TRIANGLES`].
    triangles: u64,
}

/// The most triangles a scene may instance (about 13 GiB of geometry and BVH at ~200 bytes
/// each): a file of a few kilobytes can place one big mesh under many nodes, and is refused
/// before the geometry is built rather than after memory runs out.
pub const MAX_TRIANGLES: u64 = 1 << 26;

/// Node hierarchies deeper than this are cyclic or broken.
const MAX_DEPTH: usize = 256;

impl LoadCtx<'_> {
    fn visit(&mut self, node: &gltf::Node, parent: Mat4, depth: usize) {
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
            if let Some(message) = crate::gltf_checks::camera_error(&cam, &world) {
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
            if let Some(message) = crate::gltf_checks::light_error(&light) {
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

    fn fail(&mut self, message: String) {
        if self.error.is_none() {
            self.error = Some(TracerError::Scene {
                path: self.path.to_path_buf(),
                message,
            });
        }
    }

    fn add_primitive(&mut self, mesh: &gltf::Mesh, prim: &gltf::Primitive, world: Mat4) {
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
        // gltf's reader asserts (debug) or misreads (release) an accessor whose type does not fit
        // its attribute: refuse such files before reading (found by the `scene` fuzz target).
        if let Some(message) = accessor_type_error(prim) {
            self.fail(format!(
                "mesh {mesh_name}: {message}; the file is corrupt: re-export it"
            ));
            return;
        }
        // gltf's reader indexes and subtracts unchecked (a stride below the element size, a count of
        // zero, a view past its buffer: panics found by the `scene` fuzz target): check the layout
        // of every accessor it will read first.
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
        let normals: Vec<Vec3> = reader
            .read_normals()
            .map(|it| {
                it.map(|v| (normal_m * Vec3::from_array(v)).normalize_or_zero())
                    .collect()
            })
            .unwrap_or_default();
        let uv0: Vec<Vec2> = reader
            .read_tex_coords(0)
            .map(|t| t.into_f32().map(Vec2::from_array).collect())
            .unwrap_or_default();
        let uv1: Vec<Vec2> = reader
            .read_tex_coords(1)
            .map(|t| t.into_f32().map(Vec2::from_array).collect())
            .unwrap_or_default();
        let hand = if det < 0.0 { -1.0 } else { 1.0 };
        let mut tangents: Vec<Vec4> = reader
            .read_tangents()
            .map(|it| {
                it.map(|t| {
                    let xyz = (m3 * Vec3::new(t[0], t[1], t[2])).normalize_or_zero();
                    xyz.extend(if t[3] < 0.0 { -hand } else { hand })
                })
                .collect()
            })
            .unwrap_or_default();

        let material = prim
            .material()
            .index()
            .map(|i| i as u32)
            .unwrap_or(self.default_material);
        let normal_mapped = prim.material().normal_texture();
        if tangents.is_empty()
            && let Some(nt) = normal_mapped
        {
            let set = nt.tex_coord();
            let uvs = if set == 0 { &uv0 } else { &uv1 };
            if uvs.len() == n && normals.len() == n {
                tangents = generate_tangents(&world_p, &normals, uvs, &tris);
                self.builder.warn(format!(
                    "mesh {mesh_name}: normal map without TANGENT; tangents generated from UV derivatives \
                     (not MikkTSpace, so baked normal maps may shade slightly differently)"
                ));
            }
        }
        let _ = self.doc;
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

/// The first attribute or index accessor whose type the glTF specification forbids for it.
fn accessor_type_error(prim: &gltf::Primitive) -> Option<String> {
    use gltf::Semantic;
    use gltf::accessor::{DataType, Dimensions};
    for (semantic, acc) in prim.attributes() {
        let (dims, ty) = (acc.dimensions(), acc.data_type());
        let (ok, want) = match semantic {
            Semantic::Positions | Semantic::Normals => (
                dims == Dimensions::Vec3 && ty == DataType::F32,
                "VEC3 FLOAT",
            ),
            Semantic::Tangents => (
                dims == Dimensions::Vec4 && ty == DataType::F32,
                "VEC4 FLOAT",
            ),
            Semantic::TexCoords(_) => (
                dims == Dimensions::Vec2
                    && matches!(ty, DataType::F32 | DataType::U8 | DataType::U16),
                "VEC2 FLOAT, UNSIGNED_BYTE or UNSIGNED_SHORT",
            ),
            _ => (true, ""),
        };
        if !ok {
            return Some(format!(
                "attribute {semantic:?} uses accessor {} of type {dims:?} {ty:?}, but glTF requires {want}",
                acc.index()
            ));
        }
    }
    if let Some(acc) = prim.indices()
        && (acc.dimensions() != Dimensions::Scalar
            || !matches!(
                acc.data_type(),
                DataType::U8 | DataType::U16 | DataType::U32
            ))
    {
        return Some(format!(
            "indices use accessor {} of type {:?} {:?}, but glTF requires SCALAR UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
            acc.index(),
            acc.dimensions(),
            acc.data_type()
        ));
    }
    None
}

/// Why reading accessor `acc` would go outside its data, if it would: each element, sparse index
/// and sparse value must lie inside its buffer view, and each view inside its buffer.
pub(crate) fn accessor_layout_error(
    acc: &gltf::Accessor,
    buffer_len: &dyn Fn(gltf::Buffer) -> usize,
) -> Option<String> {
    let id = acc.index();
    // Bytes `count` elements of `size` bytes at `offset` with `stride` span, if that fits in usize.
    let span = |offset: usize, count: usize, size: usize, stride: usize| {
        stride
            .checked_mul(count.checked_sub(1)?)?
            .checked_add(size)?
            .checked_add(offset)
    };
    let check_view = |what: &str,
                      view: gltf::buffer::View,
                      offset: usize,
                      count: usize,
                      size: usize|
     -> Option<String> {
        let stride = view.stride().unwrap_or(size);
        if stride < size {
            return Some(format!(
                "accessor {id}: {what} has a byteStride of {stride} bytes, less than its {size}-byte elements"
            ));
        }
        if count == 0 {
            return Some(format!("accessor {id}: {what} has a count of 0"));
        }
        let fits_view = span(offset, count, size, stride).is_some_and(|end| end <= view.length());
        if !fits_view {
            return Some(format!(
                "accessor {id}: {what} ({count} × {size} bytes, stride {stride}, offset {offset}) does not fit \
                 in bufferView {} of {} bytes",
                view.index(),
                view.length()
            ));
        }
        let have = buffer_len(view.buffer());
        if view
            .offset()
            .checked_add(view.length())
            .is_none_or(|end| end > have)
        {
            return Some(format!(
                "bufferView {} (bytes {}..+{}) runs past the end of buffer {} ({have} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                view.buffer().index()
            ));
        }
        None
    };
    if acc.count() == 0 {
        return Some(format!("accessor {id} has a count of 0"));
    }
    if let Some(view) = acc.view()
        && let Some(e) = check_view("the data", view, acc.offset(), acc.count(), acc.size())
    {
        return Some(e);
    }
    if let Some(sparse) = acc.sparse() {
        let n = sparse.count();
        let idx = sparse.indices();
        let vals = sparse.values();
        return check_view(
            "the sparse indices",
            idx.view(),
            idx.offset(),
            n,
            idx.index_type().size(),
        )
        .or_else(|| {
            check_view(
                "the sparse values",
                vals.view(),
                vals.offset(),
                n,
                acc.size(),
            )
        });
    }
    None
}

/// Per-vertex tangents: the area-weighted sum of adjacent triangles' dP/du made orthogonal to the
/// vertex normal, with handedness w chosen so that (n × t)·w points toward *decreasing* v (glTF's
/// bitangent convention).
fn generate_tangents(p: &[Vec3], n: &[Vec3], uv: &[Vec2], tris: &[[u32; 3]]) -> Vec<Vec4> {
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
                .unwrap_or_else(|| crate::frame::Frame::from_normal(ni).t);
            let w = if ni.cross(t).dot(-tv[i]) < 0.0 {
                -1.0
            } else {
                1.0
            };
            t.extend(w)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attribute_accessor_out_of_range_is_an_error() {
        // The `scene` fuzz target's third crash: POSITION names accessor 2 of none.
        let json = r#"{"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 2}}]}]}"#;
        let msg = load_gltf_slice(json.as_bytes(), Path::new("acc.gltf"))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("acc.gltf") && msg.contains("accessor 2"),
            "{msg}"
        );
    }

    #[test]
    fn image_without_mime_type_or_source_is_an_error() {
        // The `scene` fuzz target's second crash: a bufferView image without mimeType.
        for image in [r#"{"bufferView": 0}"#, r#"{"name": "nothing"}"#] {
            let json = format!(
                r#"{{"asset": {{"version": "2.0"}}, "scenes": [{{"nodes": []}}],
                "buffers": [{{"byteLength": 4, "uri": "data:application/octet-stream;base64,AAAAAA=="}}],
                "bufferViews": [{{"buffer": 0, "byteLength": 4}}], "images": [{image}]}}"#
            );
            let err = load_gltf_slice(json.as_bytes(), Path::new("img.gltf")).unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains("img.gltf") && msg.contains("image 0"), "{msg}");
        }
    }

    /// The `scene` fuzz target's sixth finding: an image bufferView past the end of its buffer.
    #[test]
    fn image_view_past_the_buffer_end_is_an_error() {
        let json = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[]}],
            "images":[{"bufferView":0,"mimeType":"image/png"}],
            "bufferViews":[{"buffer":0,"byteOffset":4,"byteLength":8}],
            "buffers":[{"byteLength":8,"uri":"data:application/octet-stream;base64,AAAAAAAAAAA="}]}"#;
        // Validation or our own check may catch it first: either way an error naming the file.
        let msg = load_gltf_slice(json.as_bytes(), Path::new("view.gltf"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("view.gltf"), "{msg}");
    }

    /// The `scene` fuzz target's seventh finding: a bufferView byteStride below the element size
    /// (10 for a VEC3 FLOAT), which gltf's reader asserts on; and its neighbours, a count of zero
    /// and an accessor past its view.
    #[test]
    fn accessor_layouts_that_leave_their_data_are_errors() {
        let scene = |accessor: &str, view: &str| {
            format!(
                r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
                "meshes":[{{"name":"m","primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
                "accessors":[{accessor}],
                "bufferViews":[{view}],
                "buffers":[{{"byteLength":36,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA"}}]}}"#
            )
        };
        let pos = |count: u32, offset: u32| {
            format!(
                r#"{{"bufferView":0,"byteOffset":{offset},"componentType":5126,"count":{count},"type":"VEC3","min":[0,0,0],"max":[0,0,0]}}"#
            )
        };
        let cases = [
            (
                pos(3, 0),
                r#"{"buffer":0,"byteLength":36,"byteStride":10}"#.to_string(),
                "byteStride of 10",
            ),
            (
                pos(0, 0),
                r#"{"buffer":0,"byteLength":36}"#.to_string(),
                "count of 0",
            ),
            (
                pos(3, 4),
                r#"{"buffer":0,"byteLength":36}"#.to_string(),
                "does not fit",
            ),
            (
                pos(2, 0),
                r#"{"buffer":0,"byteOffset":20,"byteLength":24}"#.to_string(),
                "past the end of buffer 0",
            ),
        ];
        for (accessor, view, want) in cases {
            let json = scene(&accessor, &view);
            let msg = match load_gltf_slice(json.as_bytes(), Path::new("layout.gltf")) {
                Ok(_) => panic!("{want}: loaded"),
                Err(e) => e.to_string(),
            };
            assert!(
                msg.contains("layout.gltf") && msg.contains(want),
                "{want}: {msg}"
            );
        }
    }

    /// The `scene` fuzz target's fifth finding: an attribute accessor of the wrong type (there a
    /// SCALAR UNSIGNED_SHORT NORMAL), which gltf's reader asserts on.
    #[test]
    fn attribute_of_the_wrong_accessor_type_is_an_error() {
        // POSITION is right; NORMAL is VEC2 UNSIGNED_SHORT (48 bytes of zeros serve both).
        let json = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
            "meshes":[{"name":"m","primitives":[{"attributes":{"POSITION":0,"NORMAL":1}}]}],
            "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[0,0,0]},
                         {"bufferView":0,"componentType":5123,"count":3,"type":"VEC2"}],
            "bufferViews":[{"buffer":0,"byteLength":36}],
            "buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA"}]}"#;
        let err = load_gltf_slice(json.as_bytes(), Path::new("typed.gltf")).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("typed.gltf") && msg.contains("VEC3 FLOAT") && msg.contains("mesh m"),
            "{msg}"
        );
    }

    #[test]
    fn glb_header_length_below_header_size_is_an_error() {
        // The `scene` fuzz target's first crash: GLB magic, version 0xffffffff, length 2.
        let mut bytes = b"glTF\xff\xff\xff\xff\x02\x00\x00\x00".to_vec();
        bytes.extend_from_slice(b"\x8c\x19\x00\x00JSON{\"asset\":{\"version\":\"2.0\"}}");
        for length in [0u32, 2, 11] {
            bytes[8..12].copy_from_slice(&length.to_le_bytes());
            let err = load_gltf_slice(&bytes, Path::new("short.glb")).unwrap_err();
            let msg = err.to_string();
            assert!(
                msg.contains("short.glb") && msg.contains("GLB header"),
                "{msg}"
            );
        }
    }

    #[test]
    fn required_unsupported_extension_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("draco.gltf");
        std::fs::write(
            &path,
            r#"{"asset":{"version":"2.0"},"extensionsUsed":["KHR_draco_mesh_compression"],
               "extensionsRequired":["KHR_draco_mesh_compression"],"scenes":[{"nodes":[]}],"scene":0}"#,
        )
        .unwrap();
        let err = load_gltf(&path).unwrap_err();
        let msg = err.to_string();
        assert!(
            matches!(err, TracerError::UnsupportedExtension { .. }),
            "{msg}"
        );
        assert!(
            msg.contains("KHR_draco_mesh_compression") && msg.contains("draco.gltf"),
            "{msg}"
        );
    }

    #[test]
    fn missing_file_and_garbage_are_errors_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nope.gltf");
        assert!(
            load_gltf(&missing)
                .unwrap_err()
                .to_string()
                .contains("nope.gltf")
        );
        let bad = dir.path().join("bad.glb");
        std::fs::write(&bad, b"glTF\x02\x00\x00\x00garbage").unwrap();
        let err = load_gltf(&bad).unwrap_err();
        assert!(
            matches!(err, TracerError::Gltf { .. }) && err.to_string().contains("bad.glb"),
            "{err}"
        );
    }

    /// A data-URI triangle under a node with a mirroring scale: the winding flips back, normals
    /// follow the inverse transpose, and the light and camera take the node transforms.
    #[test]
    fn embedded_buffer_mirrored_node_light_and_camera() {
        // Positions (0,0,0), (1,0,0), (0,1,0) as little-endian f32; normals all +Z.
        let mut bin = Vec::new();
        for v in [
            0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0,
            1.0,
        ] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        let b64 = base64_encode(&bin);
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},
            "extensionsUsed":["KHR_lights_punctual"],
            "extensions":{{"KHR_lights_punctual":{{"lights":[{{"type":"point","intensity":5.0,"color":[1,0.5,0.25]}}]}}}},
            "buffers":[{{"byteLength":72,"uri":"data:application/octet-stream;base64,{b64}"}}],
            "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":36}}],
            "accessors":[
              {{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
              {{"bufferView":1,"componentType":5126,"count":3,"type":"VEC3"}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}}}}]}}],
            "cameras":[{{"type":"perspective","name":"cam","perspective":{{"yfov":0.5,"znear":0.1}}}}],
            "nodes":[
              {{"mesh":0,"scale":[-2,1,1],"children":[1,2]}},
              {{"light":0,"extensions":{{"KHR_lights_punctual":{{"light":0}}}},"translation":[0,3,0]}},
              {{"camera":0,"translation":[0,0,4]}}],
            "scenes":[{{"nodes":[0]}}],"scene":0}}"#
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tri.gltf");
        std::fs::write(&path, json).unwrap();
        let scene = load_gltf(&path).unwrap();
        assert_eq!(scene.triangles.len(), 1);
        let t = scene.triangles[0];
        // Mirrored in x: the geometric normal must still agree with the (transformed) normals, +Z.
        assert!((t.ng - Vec3::Z).length() < 1e-6, "{}", t.ng);
        for &i in &t.v {
            assert!((scene.vertices[i as usize].n - Vec3::Z).length() < 1e-6);
        }
        let xs: Vec<f32> =
            t.v.iter()
                .map(|&i| scene.vertices[i as usize].p.x)
                .collect();
        assert!(xs.contains(&-2.0));
        // The light's node inherits the mirror; position (0,3,0) is unaffected by it.
        match scene.lights[0] {
            PunctualLight::Point {
                position,
                intensity,
            } => {
                assert!((position - Vec3::new(0.0, 3.0, 0.0)).length() < 1e-6);
                assert_eq!(intensity, Vec3::new(5.0, 2.5, 1.25));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(scene.cameras.len(), 1);
        assert_eq!(scene.cameras[0].name.as_deref(), Some("cam"));
        assert!(
            (scene.cameras[0].to_world.w_axis.truncate() - Vec3::new(0.0, 0.0, 4.0)).length()
                < 1e-6
        );
    }

    fn base64_encode(data: &[u8]) -> String {
        const T: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = String::new();
        for c in data.chunks(3) {
            let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
            let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
            for k in 0..4 {
                if k <= c.len() {
                    out.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
                } else {
                    out.push('=');
                }
            }
        }
        out
    }
}
