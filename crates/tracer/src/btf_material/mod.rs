//! The measured BTF material: per hit, UV → enlarged-texture texels → source texels (through the
//! roller tile set), the two directions in the texture frame, and the dataset's 9 weighted slices.
//!
//! A BTF texel already includes cos θ_i (DESIGN.md §3), which is exactly what [`crate::bsdf::Bxdf::eval`]
//! returns, so the value goes to the integrator as it is, for light sampling and for bounces alike.
//!
//! Sampling: a measured BTF has no analytic lobe to sample, and cosine sampling divides B by
//! cos θ_i, which blows up at grazing light where measured data are noisiest. We tabulate, for
//! every measured view direction, the dataset's mean reflectance over the light hemisphere on
//! equal-solid-angle bins, sample the views' tables mixed by the view interpolation weights, and
//! mix in a uniform-hemisphere fraction, so f/pdf ≤ 2π·B/ε stays bounded everywhere.
//!
//! Files: [`options`] (mode, filter, bounce rule), [`sampler`] (the tabulated sampler),
//! [`mapping`] (the dataset mapped onto a glTF material), [`bsdf`] (the material at one hit).

pub mod bsdf;
pub mod mapping;
pub mod options;
pub mod sampler;
#[cfg(test)]
mod tests;

pub use bsdf::BtfBsdf;
pub use mapping::BtfMaterial;
pub use options::{BtfFilter, BtfIndirect, BtfMode};
pub use sampler::BtfSampler;
