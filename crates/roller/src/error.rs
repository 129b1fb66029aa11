//! Errors of the Roller analysis and of tile-set files.

use std::path::PathBuf;

/// Everything that can go wrong in `roller`. Every variant says what to fix.
#[derive(Debug, thiserror::Error)]
pub enum RollerError {
    /// The feature image or slice data handed to `roller` is inconsistent.
    #[error("invalid feature data: {0}")]
    InvalidFeatures(String),
    /// Analysis parameters that cannot work with this sample.
    #[error("invalid Roller parameters: {0}")]
    InvalidParams(String),
    /// Reading or writing a tile-set file failed.
    #[error("tile set {}: {source}; check that the folder exists and is writable", path.display())]
    Io {
        /// The tile-set file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The tile-set path is not a regular file, or is larger than any tile set.
    #[error(transparent)]
    Input(#[from] fileio::InputError),
    /// The tile-set file is not one we wrote, is truncated or was altered.
    #[error("tile set {} is corrupt ({reason}); delete it and rerun `btf-trace roll`", path.display())]
    Corrupt {
        /// The tile-set file.
        path: PathBuf,
        /// What was wrong with it.
        reason: String,
    },
    /// The tile-set file was made for another dataset or other parameters.
    #[error(
        "tile set {} was made for other data or parameters (fingerprint {found:016x}, expected {expected:016x}); \
         rerun `btf-trace roll` or delete the file",
        path.display()
    )]
    FingerprintMismatch {
        /// The tile-set file.
        path: PathBuf,
        /// The fingerprint the caller asked for.
        expected: u64,
        /// The fingerprint stored in the file.
        found: u64,
    },
}
