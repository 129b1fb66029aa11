//! Errors of the tracer crate. Every variant names the file involved and, where there is one,
//! the fix.

use std::path::PathBuf;

/// Anything that can go wrong while loading a scene, preparing a render or writing an image.
#[derive(Debug, thiserror::Error)]
pub enum TracerError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The glTF parser rejected the file.
    #[error(
        "{path}: not a valid glTF 2.0 file: {message} (check it with the Khronos glTF-Validator)"
    )]
    Gltf {
        /// The scene file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// The file requires a glTF extension this renderer does not implement.
    #[error(
        "{path}: the file requires the glTF extension {extension}, which btf-trace does not support \
         (supported: {supported}); export the scene without it"
    )]
    UnsupportedExtension {
        /// The scene file.
        path: PathBuf,
        /// The extension named in `extensionsRequired`.
        extension: String,
        /// Comma-separated list of what we do support.
        supported: String,
    },
    /// The scene is well-formed glTF but cannot be rendered as it is.
    #[error("{path}: {message}")]
    Scene {
        /// The scene file (or a description for scenes built in code).
        path: PathBuf,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// An image (texture, environment map) could not be decoded.
    #[error("{path}: cannot decode image: {message}")]
    Image {
        /// The image file, or the scene file for embedded images.
        path: PathBuf,
        /// Decoder message.
        message: String,
    },
    /// An output image could not be encoded or written.
    #[error("{path}: cannot write image: {message}")]
    Output {
        /// The output file.
        path: PathBuf,
        /// What went wrong and how to fix it.
        message: String,
    },
    /// The render settings are inconsistent with the scene.
    #[error("{0}")]
    Settings(String),
    /// An input file that cannot be read: not a regular file, beyond its size limit, truncated.
    #[error(transparent)]
    Input(#[from] fileio::InputError),
    /// A BTF dataset could not be opened or read.
    #[error(transparent)]
    Btf(#[from] btf::BtfError),
    /// The Roller analysis failed.
    #[error(transparent)]
    Roller(#[from] roller::RollerError),
}

/// Shorthand for results of this crate.
pub type Result<T, E = TracerError> = std::result::Result<T, E>;
