//! BTF texture enlargement after the paper's §3.3: the **BTF Roller** analysis (double-toroidal
//! tiles cut from the measured sample by cyclic minimum-error boundary cuts) and an aperiodic,
//! stateless O(1) **corner-tile** synthesis.
//!
//! `roller` knows nothing of BTF files or glTF. The caller builds a [`FeatureImage`] from a
//! spread subset of slices ([`FeatureImage::from_slices`]: log compression and PCA), runs
//! [`analyze`] once (caching the [`TileSet`] with [`TileSet::save`] / [`TileSet::load`] under a
//! [`fingerprint`]), and at render time maps every integer texel of the enlarged texture to a
//! sample texel with [`TileSet::lookup`]. Tiles are coordinate maps, so the same cut serves every
//! slice by construction, and nothing is ever rotated or mirrored (that would change BTF
//! azimuths).
#![warn(missing_docs)]
// Numeric kernels index several arrays by the same counter; iterator rewrites hide that.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod autocorr;
pub mod corner;
pub mod eigen;
mod error;
pub mod feature;
pub mod hash;
pub mod preview;
pub mod seam;
pub mod search;
pub mod select;
pub mod tileset;
pub mod toroidal;

pub use analysis::{AnalysisParams, AnalysisReport, AnalysisTiming, analyze};
pub use error::RollerError;
pub use feature::FeatureImage;
pub use preview::{render_preview, render_repetition, side_by_side};
pub use tileset::{TileSet, fingerprint};

/// Smallest tile side the analysis considers: smaller tiles leave no room for the cuts.
pub const MIN_TILE_SIZE: usize = 8;
/// Most distinct source tiles (corner colours) supported: the set holds C⁴ tiles.
pub const MAX_TILES: u32 = 6;
