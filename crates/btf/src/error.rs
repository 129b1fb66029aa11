//! Errors of the `btf` crate: every variant names the file (or setting) at fault and the fix.

use std::path::PathBuf;

/// Everything that can go wrong while opening, decoding, caching or measuring (virtual gonioreflectometer) a BTF dataset.
///
/// The type is `Clone` so that one failed decode can be reported to every thread that waited for it
/// (single-flight decoding in [`crate::cache`]); underlying I/O and codec errors are kept as text.
#[derive(Debug, Clone, thiserror::Error)]
pub enum BtfError {
    /// A file or folder could not be read or written.
    #[error("{path}: {message}; check that the path exists and is readable/writable")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's message.
        message: String,
    },
    /// The folder holds no slice image whose name carries the four angles.
    #[error(
        "{dir}: no BTF slice images found; expected files named like `00162 tl015 pl060 tv000 pv000.jpg` or \
         `tl015_pl060_tv000_pv000.png` (jpg/jpeg/png/exr), anywhere under the folder, or a `btf.json` manifest"
    )]
    NoSlices {
        /// The dataset folder.
        dir: PathBuf,
    },
    /// Two files claim the same (light, view) pair.
    #[error(
        "{first} and {second} both hold light (θ={theta_l}°, φ={phi_l}°) view (θ={theta_v}°, φ={phi_v}°); remove one"
    )]
    DuplicateSlice {
        /// One file.
        first: PathBuf,
        /// The other file.
        second: PathBuf,
        /// Light polar angle in degrees.
        theta_l: f32,
        /// Light azimuth in degrees.
        phi_l: f32,
        /// View polar angle in degrees.
        theta_v: f32,
        /// View azimuth in degrees.
        phi_v: f32,
    },
    /// Some (light, view) pairs of the direction sets have no file.
    #[error(
        "{dir}: {} (light, view) pair(s) missing (every light must be measured under every view): {}; add the files or remove the stray directions",
        missing.len(), missing.join(", ")
    )]
    MissingSlices {
        /// The dataset folder.
        dir: PathBuf,
        /// Each missing pair, as `tlTTT plPPP tvTTT pvPPP`.
        missing: Vec<String>,
    },
    /// Slices of different sizes.
    #[error(
        "{dir}: every slice must be {width}×{height} (the most common size), but {} file(s) differ: {}; resample or remove them",
        files.len(), files.join(", ")
    )]
    SliceSizeMismatch {
        /// The dataset folder.
        dir: PathBuf,
        /// Expected width.
        width: u32,
        /// Expected height.
        height: u32,
        /// Each offending file with its size.
        files: Vec<String>,
    },
    /// An image could not be decoded.
    #[error(
        "{path}: cannot decode slice image: {message}; re-export it as 8/16-bit PNG, JPEG or EXR"
    )]
    Decode {
        /// The image file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// A binary `.btf` file is malformed, truncated, or in a format btf-trace does not read.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        message: String,
    },
    /// The `btf.json` manifest is malformed or inconsistent.
    #[error("{path}: invalid manifest: {message}")]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// An encoding name that is not `linear`, `srgb` or `gamma(g)`.
    #[error(
        "unknown channel encoding `{0}`; use `linear`, `srgb` or `gamma(G)` with G > 0, e.g. `gamma(2.2)`"
    )]
    BadEncoding(String),
    /// The cache budget cannot hold the slices of one evaluation.
    #[error(
        "BTF cache budget of {budget} bytes is below the {minimum} bytes one evaluation needs \
         (9 slices of {slice_bytes} bytes); raise --btf-cache to at least {minimum}"
    )]
    BudgetTooSmall {
        /// The requested budget.
        budget: usize,
        /// Nine slices.
        minimum: usize,
        /// One decoded slice.
        slice_bytes: usize,
    },
    /// A slice index outside the dataset.
    #[error(
        "slice (light {light}, view {view}) is outside the dataset ({lights} lights × {views} views)"
    )]
    SliceIndex {
        /// Light index.
        light: u32,
        /// View index.
        view: u32,
        /// Number of lights.
        lights: u32,
        /// Number of views.
        views: u32,
    },
    /// A decoded slice does not match what the dataset declared.
    #[error(
        "{path}: decoded slice is {got}, expected {expected}; re-export the file to match the dataset"
    )]
    SliceMismatch {
        /// The file.
        path: PathBuf,
        /// What the dataset declares.
        expected: String,
        /// What the file holds.
        got: String,
    },
    /// A file that cannot be an input: not a regular file, beyond its size limit, or truncated.
    #[error(transparent)]
    Input(#[from] fileio::InputError),
    /// Invalid gonioreflectometer or evaluation options.
    #[error("invalid option: {0}")]
    Options(String),
}

impl BtfError {
    /// An [`BtfError::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, err: &std::io::Error) -> Self {
        BtfError::Io {
            path: path.into(),
            message: err.to_string(),
        }
    }
}

/// Shorthand for results of this crate.
pub type Result<T, E = BtfError> = std::result::Result<T, E>;
