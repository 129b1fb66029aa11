//! Reading input files that may be hostile: every reader of the project (scenes, glTF buffers and
//! textures, BTF slices and manifests, environment maps, tile caches) goes through this crate.
//!
//! - Only regular files are opened: a FIFO would block forever, `/dev/zero` or `/dev/urandom`
//!   would never end, a folder is not data. The check happens before `open` (so opening a FIFO
//!   cannot hang) and again on the opened handle (so a swap in between is still caught).
//! - No read goes past a stated limit: [`read_limited`] refuses a file larger than its limit
//!   before reading a byte, and reads through `take(limit + 1)` so a file that grows (or a
//!   `/proc` file that claims 0 bytes) still cannot exceed it. [`read_prefix`] reads exactly the
//!   bytes a format declares (a glTF buffer's `byteLength`) from a file that may be larger.
//! - Errors name the file, what it was read as, and the fix.
//!
//! Outputs go the other way through [`AtomicFile`] ([`atomic`]): a temporary in the destination's
//! folder, renamed over it once complete, removed on failure and on Ctrl-C.

#![warn(missing_docs)]

pub mod atomic;

pub use atomic::{AtomicFile, remove_temporaries, write_atomic};

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Why an input file could not be read.
#[derive(Debug, Clone, thiserror::Error)]
pub enum InputError {
    /// The operating system refused (missing file, permissions, I/O error).
    #[error("{path}: cannot read the {what}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the file was read as, e.g. "scene" or "slice image".
        what: String,
        /// The operating system's message.
        message: String,
    },
    /// The path is not a regular file.
    #[error("{path}: the {what} is {kind}, not a regular file; give the path of a file")]
    NotRegular {
        /// The path.
        path: PathBuf,
        /// What the file was read as.
        what: String,
        /// What it is instead ("a FIFO (named pipe)", "a character device", ...).
        kind: &'static str,
    },
    /// The file is larger than the stated limit for its kind.
    #[error(
        "{path}: the {what} is {size} bytes, more than the {limit}-byte limit for a {what}; \
         this is not a file btf-trace can use (check the path)"
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// What the file was read as.
        what: String,
        /// Its size (or at least this many bytes when it grew while being read).
        size: u64,
        /// The limit.
        limit: u64,
    },
    /// The file holds fewer bytes than its format declares.
    #[error(
        "{path}: the {what} should hold {need} bytes but the file has only {have}; \
         the file is truncated: copy or export it again"
    )]
    Short {
        /// The file.
        path: PathBuf,
        /// What the file was read as.
        what: String,
        /// Bytes the file holds.
        have: u64,
        /// Bytes the format declares.
        need: u64,
    },
}

fn io_err(path: &Path, what: &str, e: &std::io::Error) -> InputError {
    InputError::Io {
        path: path.to_path_buf(),
        what: what.to_string(),
        message: e.to_string(),
    }
}

fn kind_of(ft: std::fs::FileType) -> Option<&'static str> {
    if ft.is_file() {
        return None;
    }
    if ft.is_dir() {
        return Some("a folder");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if ft.is_char_device() {
            return Some("a character device");
        }
        if ft.is_block_device() {
            return Some("a block device");
        }
        if ft.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// What an existing `path` is when it is not a regular file ("a folder", "a FIFO (named pipe)",
/// ...); `None` for a regular file or a path that does not exist. An output must not replace
/// such an entry: renaming a finished image over a FIFO or a device node destroys it.
pub fn not_regular_kind(path: &Path) -> Option<&'static str> {
    std::fs::metadata(path)
        .ok()
        .and_then(|m| kind_of(m.file_type()))
}

/// Opens `path` for reading if (and only if) it is a regular file (symbolic links followed):
/// the open file and its size in bytes.
pub fn open_regular(path: &Path, what: &str) -> Result<(File, u64), InputError> {
    let not_regular = |kind| InputError::NotRegular {
        path: path.to_path_buf(),
        what: what.to_string(),
        kind,
    };
    // Before opening: opening a FIFO for reading blocks until a writer appears.
    let meta = std::fs::metadata(path).map_err(|e| io_err(path, what, &e))?;
    if let Some(kind) = kind_of(meta.file_type()) {
        return Err(not_regular(kind));
    }
    let file = File::open(path).map_err(|e| io_err(path, what, &e))?;
    // After opening: the path may have been replaced in between.
    let meta = file.metadata().map_err(|e| io_err(path, what, &e))?;
    if let Some(kind) = kind_of(meta.file_type()) {
        return Err(not_regular(kind));
    }
    Ok((file, meta.len()))
}

/// The size of the regular file at `path`, without reading it.
pub fn regular_len(path: &Path, what: &str) -> Result<u64, InputError> {
    let meta = std::fs::metadata(path).map_err(|e| io_err(path, what, &e))?;
    match kind_of(meta.file_type()) {
        Some(kind) => Err(InputError::NotRegular {
            path: path.to_path_buf(),
            what: what.to_string(),
            kind,
        }),
        None => Ok(meta.len()),
    }
}

/// Reads the whole regular file at `path`, refusing it (before reading) when it is larger than
/// `limit` bytes.
pub fn read_limited(path: &Path, what: &str, limit: u64) -> Result<Vec<u8>, InputError> {
    let (file, len) = open_regular(path, what)?;
    let too_large = |size| InputError::TooLarge {
        path: path.to_path_buf(),
        what: what.to_string(),
        size,
        limit,
    };
    if len > limit {
        return Err(too_large(len));
    }
    // The size is a hint (files grow, /proc files report 0): `take` is the bound.
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| io_err(path, what, &e))?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// [`read_limited`] as UTF-8 text.
pub fn read_text_limited(path: &Path, what: &str, limit: u64) -> Result<String, InputError> {
    let bytes = read_limited(path, what, limit)?;
    String::from_utf8(bytes).map_err(|e| InputError::Io {
        path: path.to_path_buf(),
        what: what.to_string(),
        message: format!("not UTF-8 text ({e})"),
    })
}

/// Reads exactly the first `len` bytes of the regular file at `path` (the size its format
/// declares); the file may be longer, never shorter. `limit` bounds `len` itself.
pub fn read_prefix(path: &Path, what: &str, len: u64, limit: u64) -> Result<Vec<u8>, InputError> {
    if len > limit {
        return Err(InputError::TooLarge {
            path: path.to_path_buf(),
            what: what.to_string(),
            size: len,
            limit,
        });
    }
    let (file, have) = open_regular(path, what)?;
    let short = |have| InputError::Short {
        path: path.to_path_buf(),
        what: what.to_string(),
        have,
        need: len,
    };
    if have < len {
        return Err(short(have));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(len)
        .read_to_end(&mut bytes)
        .map_err(|e| io_err(path, what, &e))?;
    if (bytes.len() as u64) < len {
        return Err(short(bytes.len() as u64));
    }
    Ok(bytes)
}

/// True when `a` and `b` name the same file (same device and inode on Unix; the same canonical
/// path elsewhere). A path that does not exist is the same as nothing.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(a), std::fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        }
    }
}

/// The fewest bytes a PNG of `width × height` pixels can take: a filter byte and at least one
/// bit per pixel per row, deflated at most 1032:1 (deflate's ceiling). A header claiming more
/// than the file can hold is a truncated or forged file, refused before decoding.
pub fn png_min_len(width: u32, height: u32) -> u64 {
    (height as u64 * (1 + (width as u64).div_ceil(8))) / 1032
}

/// The fewest bytes of an OpenEXR file whose headers declare `chunks` chunks in all: an 8-byte
/// offset-table entry, and a coordinate and a byte count of 4 bytes each, per chunk.
pub fn exr_min_len(chunks: u64) -> u64 {
    chunks.saturating_mul(16)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_files_read_within_their_limit() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("a.bin");
        std::fs::write(&f, b"0123456789").unwrap();
        assert_eq!(read_limited(&f, "test file", 10).unwrap(), b"0123456789");
        let e = read_limited(&f, "test file", 9).unwrap_err().to_string();
        assert!(
            e.contains("a.bin") && e.contains("10 bytes") && e.contains("9-byte"),
            "{e}"
        );
        assert_eq!(read_prefix(&f, "buffer", 4, 100).unwrap(), b"0123");
        let e = read_prefix(&f, "buffer", 11, 100).unwrap_err().to_string();
        assert!(e.contains("only 10") && e.contains("11 bytes"), "{e}");
        assert!(
            read_prefix(&f, "buffer", 11, 10)
                .unwrap_err()
                .to_string()
                .contains("limit")
        );
        assert!(same_file(&f, &dir.path().join(".").join("a.bin")));
        assert_eq!(not_regular_kind(&f), None);
        assert_eq!(not_regular_kind(&dir.path().join("missing")), None);
        assert_eq!(not_regular_kind(dir.path()), Some("a folder"));
        assert!(!same_file(&f, &dir.path().join("missing")));
    }

    #[test]
    fn folders_and_devices_are_refused_without_reading() {
        let dir = tempfile::tempdir().unwrap();
        let e = read_limited(dir.path(), "scene", 1 << 30).unwrap_err();
        assert!(
            matches!(
                e,
                InputError::NotRegular {
                    kind: "a folder",
                    ..
                }
            ),
            "{e}"
        );
        #[cfg(unix)]
        {
            let e = read_limited(Path::new("/dev/zero"), "scene", 1 << 30).unwrap_err();
            assert!(e.to_string().contains("character device"), "{e}");
        }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe.gltf");
        let ok = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !ok.is_ok_and(|s| s.success()) {
            return; // no mkfifo on this machine
        }
        let e = read_limited(&fifo, "scene", 1 << 30).unwrap_err();
        assert!(e.to_string().contains("FIFO"), "{e}");
    }
}
