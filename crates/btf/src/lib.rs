//! Measured bidirectional texture functions (BTFs): datasets, angles, direction interpolation, a
//! memory-bounded slice cache, evaluation and a virtual gonioreflectometer (the sampler of Hatka & Haindl,
//! "BTF Rendering in Blender", §2.1, §3.1, §3.2).
//!
//! Conventions (frame, azimuth origin, units, layout) follow `docs/DESIGN.md` §2–§6.
#![warn(missing_docs)]

pub mod convention;
mod delaunay;
pub mod directions;
pub mod error;
pub mod frame;
pub mod slice;

pub use convention::AzimuthConvention;
pub use directions::{DirectionInterpolator, DirectionSet, Interpolation};
pub use error::BtfError;
pub use frame::{Frame, Spherical};
pub use slice::{Encoding, SampleKind, Slice, SliceData};
