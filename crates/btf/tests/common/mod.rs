//! Shared helpers: scratch folders and small synthetic datasets.
#![allow(dead_code)]

use btf::{DirectionSpec, FileKind, GonioOptions, ProceduralMaterial, measure};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A fresh scratch folder, removed on drop.
pub struct Scratch(pub PathBuf);

impl Scratch {
    pub fn new(tag: &str) -> Scratch {
        static N: AtomicUsize = AtomicUsize::new(0);
        let p = std::env::temp_dir().join(format!(
            "btf-test-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Scratch(p)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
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
