//! The path-tracing core of btf-trace.
//!
//! A glTF 2.0 file becomes a flat, world-space [`scene::Scene`] (triangles with per-vertex normals,
//! two UV sets and tangents, per-triangle dP/du and dP/dv, materials, cameras, punctual lights).
//! [`accel::Accel`] wraps an obvhs CWBVH over its triangles, [`integrator`] is a unidirectional
//! path tracer with next-event estimation and multiple importance sampling, and [`render::render`]
//! drives it over image tiles with rayon into a box-filtered [`film::Film`] that
//! [`image_io`] writes as EXR or PNG.
//!
//! # One camera ray, file by file
//!
//! 1. `render.rs` splits the image into tiles and, per pixel sample, makes the sample's random
//!    stream (`sampler.rs`: [`sampler::PixelSampler`], Owen-scrambled Sobol from `sobol.rs` by
//!    default) and asks `camera.rs` for a ray.
//! 2. `integrator.rs` ([`integrator::Integrator::li`]) traces it: `accel.rs` finds the closest
//!    triangle, and [`scene::Scene::interaction`] (`scene.rs`) turns the hit into a
//!    [`interaction::SurfaceInteraction`] (`interaction.rs`): position, normals, UV, and the
//!    **texture frame** ([`btf::Frame`], `crates/btf/src/frame.rs`: tangent along +u, bitangent along +v, shading normal;
//!    DESIGN.md §2) in which BTF angles are measured.
//! 3. The hit's material (`material.rs`, [`material::Material::bsdf`]) becomes a
//!    [`bsdf::Bsdf`] (`bsdf.rs`): the glTF metallic-roughness BRDF (GGX from `microfacet.rs`),
//!    a Lambertian, or a BTF. A BTF material is `btf_material/` — `mapping.rs` maps the UV
//!    through the roller tile set (`btf_tiles.rs` builds or loads it, `btf_assign.rs` decides
//!    which glTF material gets which dataset, `btf_params.rs` reads per-material settings from
//!    glTF extras) to four source texels, `bsdf.rs` is the per-hit BSDF with the view weights
//!    worked out once, `sampler.rs` the tabulated importance sampler of incident directions.
//! 4. Evaluating the BTF leaves the tracer: the `btf` crate's [`btf::Btf::eval_taps`]
//!    (`crates/btf/src/evaluator.rs`) takes the (light, view, weight) triples that
//!    `crates/btf/src/directions.rs` interpolates between measured directions (Delaunay
//!    triangles from `delaunay.rs`) and reads the four texels from each slice — decoded slices
//!    through the bounded `cache.rs` (`slice.rs` holds one), or resident factors (`factored.rs`,
//!    Bonn `.btf` files read by `ubo2014/`).
//! 5. Back in `integrator.rs`: one light is drawn by power (`light_sampler.rs`, `light.rs`;
//!    the environment in `env.rs`), a shadow ray is traced, and the BSDF (or, for a BTF, its
//!    tabulated sampler) draws the next direction; MIS weights combine both strategies.
//! 6. `render.rs` sums each pixel's samples and stores their mean in the [`film::Film`]
//!    (`film.rs`); `image_io.rs` (or `part.rs` for crop/tile parts with their header record)
//!    writes the file. `aov.rs` renders the first-hit outputs (texture-space angles, UV, normals,
//!    albedo) that stop after step 3.
//!
//! Before step 1, `loader/` has read the glTF file into the scene (`texture.rs` holds its
//! images): `loader/mod.rs` runs the load, `workarounds.rs` refuses what the gltf crate would
//! panic on, `import.rs` reads buffers and images within the sizes the file states,
//! `textures.rs` decodes images, `materials.rs` converts materials, `node_graph.rs` checks that
//! the nodes form trees, `nodes.rs` walks them (transforms, cameras, lights), `mesh.rs` reads
//! primitives and their attributes, `tangents.rs` generates MikkTSpace tangents for normal maps, and
//! `ranges.rs` checks physical parameters against the ranges of the specification. For an
//! animation, `animation.rs` samples the file's channels at a frame's time,
//! `pose.rs` re-places meshes, cameras and lights from the node hierarchy, and `refit.rs` updates
//! the BVH's boxes instead of rebuilding it.
//!
//! Conventions (directions, frames, units) are those of `docs/DESIGN.md`.
#![warn(missing_docs)]

pub mod accel;
pub mod animation;
pub mod aov;
pub mod bsdf;
pub mod btf_assign;
pub mod btf_material;
pub mod btf_params;
pub mod btf_tiles;
pub mod camera;
pub mod distribution;
pub mod env;
pub mod error;
pub mod film;
pub mod image_io;
pub mod integrator;
pub mod interaction;
pub mod light;
pub mod light_sampler;
pub mod loader;
pub mod material;
pub mod microfacet;
pub mod part;
pub mod pose;
pub mod refit;
pub mod render;
pub mod sampler;
pub mod sampling;
pub mod scene;
pub mod sobol;
pub mod texture;
#[cfg(target_arch = "x86_64")]
mod wide8;

pub use error::TracerError;
pub use render::{CameraSelect, RenderSettings, RenderStats, Rendered, render, render_with_accel};
pub use scene::Scene;
