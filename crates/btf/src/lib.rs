//! Measured bidirectional texture functions (BTFs): datasets, angles, direction interpolation, a
//! memory-bounded slice cache, evaluation and a virtual gonioreflectometer (the sampler of Hatka & Haindl,
//! "BTF Rendering in Blender", §2.1, §3.1, §3.2).
//!
//! Conventions (frame, azimuth origin, units, layout) follow `docs/DESIGN.md` §2–§6.
#![warn(missing_docs)]

pub mod cache;
pub mod convention;
pub mod dataset;
mod delaunay;
pub mod directions;
pub mod error;
pub mod frame;
mod imageio;
pub mod info;
pub mod manifest;
pub mod material;
pub mod slice;
pub mod synth;
mod ubo2003;

pub use cache::{CacheStats, SliceCache};
pub use convention::AzimuthConvention;
pub use dataset::{SliceSource, Ubo2003Folder, open};
pub use directions::{DirectionInterpolator, DirectionSet, Interpolation};
pub use error::BtfError;
pub use frame::{Frame, Spherical};
pub use imageio::FileKind;
pub use info::{DatasetInfo, describe};
pub use material::{Btf, BtfOptions, SliceSet};
pub use slice::{Encoding, SampleKind, Slice, SliceData};
pub use synth::{DirectionSpec, SynthMaterial, SynthOptions, SynthReport, synthesize};
