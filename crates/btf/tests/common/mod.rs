//! Shared helpers: scratch folders and small synthetic datasets.
#![allow(dead_code)]

use btf::{DirectionSpec, FileKind, GonioOptions, ProceduralMaterial, measure};
use std::path::PathBuf;

/// A scratch folder: its path, and the folder when it is removed on drop.
pub struct Scratch(pub PathBuf, Option<tempfile::TempDir>);

impl Scratch {
    /// A new folder whose name contains `tag` (for reading test failures), removed on drop.
    pub fn new(tag: &str) -> Scratch {
        let dir = tempfile::Builder::new()
            .prefix(&format!("btf-test-{tag}-"))
            .tempdir()
            .unwrap();
        Scratch(dir.path().to_path_buf(), Some(dir))
    }

    /// A folder the caller made and keeps (not removed on drop).
    pub fn kept(path: PathBuf) -> Scratch {
        Scratch(path, None)
    }
}

pub fn small_opts(material: ProceduralMaterial, size: u32, format: FileKind) -> GonioOptions {
    GonioOptions {
        material,
        size,
        lights: DirectionSpec::coarse(),
        views: DirectionSpec::coarse(),
        format,
        seed: 7,
        exposure: 2.0,
        write_manifest: true,
    }
}

/// A 16×16 coarse-ring (19 × 19) fabric dataset.
pub fn small_dataset(tag: &str, format: FileKind, manifest: bool) -> Scratch {
    let s = Scratch::new(tag);
    let mut o = small_opts(ProceduralMaterial::Fabric, 16, format);
    o.write_manifest = manifest;
    measure(&s.0, &o).unwrap();
    s
}
