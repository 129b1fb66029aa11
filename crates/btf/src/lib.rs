//! Measured bidirectional texture functions (BTFs): datasets, angles, direction interpolation, a
//! memory-bounded slice cache, evaluation and a virtual gonioreflectometer (the sampler of Hatka & Haindl,
//! "BTF Rendering in Blender", §2.1, §3.1, §3.2).
//!
//! Conventions (frame, azimuth origin, units, layout) follow `docs/DESIGN.md` §2–§6:
//! directions point away from the surface, in the texture frame (t_u, t_v, n) of [`Frame`]; the dataset's
//! azimuth convention (Bonn by default) is applied inside this crate; values include cos θ_i.
//!
//! ```no_run
//! use btf::{Btf, BtfOptions, Frame};
//! use glam::Vec3;
//! # fn main() -> Result<(), btf::BtfError> {
//! let b = Btf::open("wood/".as_ref(), BtfOptions { cache_budget: 512 << 20, ..Default::default() })?;
//! let frame = Frame::from_uv_derivatives(Vec3::X, Vec3::Y, Vec3::Z).expect("non-degenerate UVs");
//! let (to_light, to_eye) = (Vec3::new(0.3, 0.2, 1.0).normalize(), Vec3::Z);
//! let rgb = b.eval(12.5, 40.5, frame.to_local(to_light), frame.to_local(to_eye))?;
//! println!("B = {rgb}; {}", b.stats());
//! # Ok(()) }
//! ```
#![warn(missing_docs)]

pub mod cache;
pub mod compress;
pub mod convention;
pub mod dataset;
mod delaunay;
pub mod directions;
pub mod error;
pub mod evaluator;
pub mod factored;
pub mod frame;
pub mod gonio;
mod image_io;
pub mod info;
pub mod manifest;
pub mod slice;
pub mod striped;
mod ubo2003;
pub mod ubo2014;

pub use cache::{CacheStats, Guard, SliceCache, pin};
pub use compress::{CompressOptions, CompressReport, Rank, compress};
pub use convention::AzimuthConvention;
pub use dataset::{SliceSource, Ubo2003Folder, open};
pub use directions::{DirectionInterpolator, DirectionSet, Interpolation, Weights3, combine};
pub use error::BtfError;
pub use evaluator::{Btf, BtfOptions, SliceMeans, SliceSet};
pub use factored::Factors;
pub use frame::{Frame, Spherical};
pub use gonio::{DirectionSpec, GonioOptions, GonioReport, ProceduralMaterial, measure};
pub use image_io::FileKind;
pub use info::{DatasetInfo, describe};
pub use slice::{Encoding, SampleKind, Slice, SliceData};
pub use striped::StripedCounter;
pub use ubo2003::parse_name;
pub use ubo2014::{ColorModel, Ubo2014File};
