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
//!
//! ```
//! use roller::{AnalysisParams, FeatureImage, TileSet, analyze, fingerprint};
//! # fn main() -> Result<(), roller::RollerError> {
//! // Two 48×48 "slices" of a woven-looking sample (the caller decodes real ones through `btf`).
//! let (w, h) = (48, 48);
//! let slice = |gain: f32| -> Vec<[f32; 3]> {
//!     (0..w * h)
//!         .map(|p| {
//!             let (x, y) = ((p % w) as f32, (p / w) as f32);
//!             let v = 1.0 + 0.5 * (x * 0.7).sin() * (y * 0.5).cos() + 0.1 * ((p * 7919) % 13) as f32 / 13.0;
//!             [gain * v, gain * v * 0.8, gain * v * 0.5]
//!         })
//!         .collect()
//! };
//! let features = FeatureImage::from_slices(w, h, &[slice(1.0), slice(0.3)], 4)?;
//! let params = AnalysisParams { tiles: 2, ..Default::default() };
//! let mut tiles = analyze(&features, &params)?;
//! println!("tile {} px, seam cost {:.2}", tiles.report().tile_size, tiles.report().seam_cost);
//!
//! // Any integer texel of the enlarged texture, negative included, maps to a sample texel.
//! let (sx, sy) = tiles.lookup(-123_456, 789);
//! assert!(sx < 48 && sy < 48);
//!
//! // Cache on disk under a fingerprint of the dataset and parameters.
//! let fp = fingerprint("my-dataset: 2 slices, 4 components", &params);
//! tiles.set_fingerprint(fp);
//! let path = std::env::temp_dir().join(format!("roller-doc-{}.tiles", std::process::id()));
//! tiles.save(&path)?;
//! assert_eq!(TileSet::load(&path, fp)?, tiles);
//! # std::fs::remove_file(&path).ok();
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]
// Numeric kernels index several arrays by the same counter; iterator rewrites hide that.
#![allow(clippy::needless_range_loop)]

mod analysis;
mod autocorr;
mod corner;
mod eigen;
mod error;
mod feature;
pub mod hash;
mod lattice;
mod motif;
mod preview;
mod repetition;
mod seam;
mod search;
mod select;
mod tileset;
mod toroidal;
mod wrap;

pub use analysis::{AnalysisParams, AnalysisReport, AnalysisTiming, LatticeMode, analyze};
pub use corner::{corners_of, id_of};
pub use error::RollerError;
pub use feature::FeatureImage;
pub use lattice::{LARGE_STRUCTURE_MIN, Lattice, LatticeReport, Regularity};
pub use preview::{render_preview, render_repetition, side_by_side};
pub use repetition::correlation_at;
pub use tileset::{MAX_TILESET_BYTES, TileSet, fingerprint};

/// Smallest tile side the analysis considers: smaller tiles leave no room for the cuts.
pub const MIN_TILE_SIZE: usize = 8;
/// Most distinct source tiles (corner colours) supported: the set holds C⁴ tiles.
pub const MAX_TILES: u32 = 6;
