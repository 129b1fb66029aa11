//! The path-tracing core of btf-trace.
//!
//! A glTF 2.0 file becomes a flat, world-space [`scene::Scene`] (triangles with per-vertex normals,
//! two UV sets and tangents, per-triangle dP/du and dP/dv, materials, cameras, punctual lights).
//! [`accel::Accel`] wraps an obvhs CWBVH over its triangles, [`integrator`] is a unidirectional
//! path tracer with next-event estimation and multiple importance sampling, and [`render::render`]
//! drives it over image tiles with rayon into a box-filtered [`film::Film`] that
//! [`image_io`] writes as EXR or PNG.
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
pub mod frame;
pub mod gltf_checks;
pub mod gltf_import;
pub mod image_io;
pub mod integrator;
pub mod interaction;
pub mod light;
pub mod light_sampler;
pub mod loader;
pub mod material;
pub mod microfacet;
pub mod node_graph;
pub mod part;
pub mod pose;
pub mod refit;
pub mod render;
pub mod sampler;
pub mod sampling;
pub mod scene;
pub mod sobol;
pub mod texture;

pub use error::TracerError;
pub use render::{CameraSelect, RenderSettings, RenderStats, Rendered, render, render_with_accel};
pub use scene::Scene;
