//! Writing output files atomically: the bytes go to a temporary file in the destination's folder
//! (same file system, so the final rename is atomic), which replaces the destination only once it
//! is complete. A reader, a crash or Ctrl-C never sees a half-written output, and a failed write
//! leaves the destination as it was.
//!
//! Every writer of the project (rendered images, BTF slices and manifests, `.btf` files, tile
//! caches, farm scripts) goes through [`AtomicFile`]. The temporary is named
//! `.NAME.XXXXXX.tmp.EXT` (hidden, unique per call, the destination's extension kept for encoders
//! that look at it), is removed when the write fails or the [`AtomicFile`] is dropped without
//! [`AtomicFile::commit`], and is listed for [`remove_temporaries`], which a signal handler that
//! exits at once calls.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tempfile::NamedTempFile;

/// Temporaries being written now, for [`remove_temporaries`].
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn track(tmp: &Path, on: bool) {
    let mut list = TEMPORARIES.lock().unwrap_or_else(|p| p.into_inner());
    list.retain(|p| p != tmp);
    if on {
        list.push(tmp.to_path_buf());
    }
}

/// Removes every temporary this process is writing through [`AtomicFile`] (for a signal handler
/// that exits immediately: the destinations stay as they were).
pub fn remove_temporaries() {
    let list = TEMPORARIES
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .clone();
    for p in list {
        let _ = std::fs::remove_file(p);
    }
}

/// An output file being written: a temporary next to the destination that [`AtomicFile::commit`]
/// renames over it. Dropped without a commit, it removes the temporary.
#[derive(Debug)]
pub struct AtomicFile {
    /// `None` once committed.
    tmp: Option<NamedTempFile>,
    dest: PathBuf,
}

impl AtomicFile {
    /// Creates the temporary for `dest` in `dest`'s folder (the current folder for a bare name).
    pub fn new(dest: &Path) -> io::Result<AtomicFile> {
        let dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "output".into());
        let suffix = match dest.extension() {
            Some(e) => format!(".tmp.{}", e.to_string_lossy()),
            None => ".tmp".to_string(),
        };
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(&suffix);
        // tempfile creates owner-only files; an output is created as any other file (0666 less
        // the umask).
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let tmp = builder.tempfile_in(dir)?;
        track(tmp.path(), true);
        Ok(AtomicFile {
            tmp: Some(tmp),
            dest: dest.to_path_buf(),
        })
    }

    /// The temporary's path, for encoders that write to a path rather than to a [`File`].
    pub fn path(&self) -> &Path {
        self.temp().path()
    }

    /// The destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// The temporary, open for writing.
    pub fn file(&mut self) -> &mut File {
        self.temp_mut().as_file_mut()
    }

    fn temp(&self) -> &NamedTempFile {
        self.tmp
            .as_ref()
            .expect("an AtomicFile is used only until its commit")
    }

    fn temp_mut(&mut self) -> &mut NamedTempFile {
        self.tmp
            .as_mut()
            .expect("an AtomicFile is used only until its commit")
    }

    /// Flushes the temporary to disk and renames it over the destination.
    pub fn commit(self) -> io::Result<()> {
        self.temp().as_file().sync_all()?;
        self.commit_unsynced()
    }

    /// Renames the temporary over the destination without waiting for the disk: as atomic for
    /// readers and for a crash of the process, but a power loss may leave an empty file. For bulk
    /// outputs of many files (a dataset's slices), where a flush per file would cost more than the
    /// write, and which a manifest written last with [`AtomicFile::commit`] completes.
    pub fn commit_unsynced(mut self) -> io::Result<()> {
        let tmp = self.tmp.take().expect("an AtomicFile is committed once");
        let tmp_path = tmp.path().to_path_buf();
        // On failure the error's file drops at the end of this statement, removing the temporary.
        let result = tmp.persist(&self.dest).map(drop).map_err(|e| e.error);
        track(&tmp_path, false);
        result
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.temp_mut().write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.temp_mut().flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // The NamedTempFile removes the file itself; only the listing is ours.
        if let Some(tmp) = &self.tmp {
            track(tmp.path(), false);
        }
    }
}

/// Writes `bytes` to `dest` atomically and durably.
pub fn write_atomic(dest: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::new(dest)?;
    f.write_all(bytes)?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`remove_temporaries`] removes every write in flight in the process: the tests that write
    /// take turns.
    static TURN: Mutex<()> = Mutex::new(());

    fn turn() -> std::sync::MutexGuard<'static, ()> {
        TURN.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn commit_replaces_the_destination_and_leaves_no_temporary() {
        let _turn = turn();
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("out.exr");
        std::fs::write(&dest, b"old").unwrap();
        let mut f = AtomicFile::new(&dest).unwrap();
        let tmp = f.path().to_path_buf();
        assert_eq!(tmp.parent(), Some(dir.path()));
        let tmp_name = tmp.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            tmp_name.starts_with(".out.exr.") && tmp_name.ends_with(".tmp.exr"),
            "{tmp_name}"
        );
        f.write_all(b"new bytes").unwrap();
        // Until the commit, readers see the old file.
        assert_eq!(std::fs::read(&dest).unwrap(), b"old");
        f.commit().unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"new bytes");
        assert_eq!(names(dir.path()), ["out.exr"]);
        write_atomic(&dest, b"again").unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"again");
        assert_eq!(names(dir.path()), ["out.exr"]);
    }

    #[test]
    fn a_write_dropped_before_its_commit_leaves_the_destination_as_it_was() {
        let _turn = turn();
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("btf.json");
        std::fs::write(&dest, b"{}").unwrap();
        let mut f = AtomicFile::new(&dest).unwrap();
        f.write_all(b"{\"half\":").unwrap();
        let tmp = f.path().to_path_buf();
        assert!(TEMPORARIES.lock().unwrap().contains(&tmp));
        drop(f);
        assert_eq!(std::fs::read(&dest).unwrap(), b"{}");
        assert_eq!(names(dir.path()), ["btf.json"]);
        assert!(!TEMPORARIES.lock().unwrap().contains(&tmp));
    }

    #[test]
    fn remove_temporaries_deletes_writes_in_flight() {
        let _turn = turn();
        let dir = tempfile::tempdir().unwrap();
        let f = AtomicFile::new(&dir.path().join("image.png")).unwrap();
        assert!(f.path().exists());
        remove_temporaries();
        assert!(!f.path().exists());
        assert_eq!(names(dir.path()), Vec::<String>::new());
    }

    #[test]
    fn concurrent_writes_to_one_destination_use_distinct_temporaries() {
        let _turn = turn();
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("tiles.bin");
        let a = AtomicFile::new(&dest).unwrap();
        let b = AtomicFile::new(&dest).unwrap();
        assert_ne!(a.path(), b.path());
    }

    #[test]
    fn a_missing_folder_is_an_error_and_writes_nothing() {
        let _turn = turn();
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("missing").join("out.png");
        assert!(AtomicFile::new(&dest).is_err());
        assert!(write_atomic(&dest, b"x").is_err());
        assert!(!dest.exists());
    }

    #[cfg(unix)]
    #[test]
    fn outputs_get_the_permissions_of_an_ordinary_new_file() {
        let _turn = turn();
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        std::fs::write(&plain, b"x").unwrap();
        let dest = dir.path().join("atomic");
        write_atomic(&dest, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&dest), mode(&plain));
    }
}
