//! Slice images through the dataset reader: the input becomes the only slice file of a UBO2003
//! folder (first byte: PNG, JPEG or EXR file name; the rest: its contents), which `btf::open`
//! probes and `decode` reads. Never panics, never allocates beyond the header limits, and a slice
//! it accepts has the size the probe found and (for float data) finite, non-negative values.
#![no_main]

use btf::{SliceData, SliceSource};
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn folders() -> &'static [PathBuf; 3] {
    static DIRS: OnceLock<[PathBuf; 3]> = OnceLock::new();
    DIRS.get_or_init(|| {
        let root = std::env::temp_dir().join(format!("btf-fuzz-slices-{}", std::process::id()));
        ["png", "jpg", "exr"].map(|ext| {
            let d = root.join(ext);
            std::fs::create_dir_all(&d).expect("scratch folder");
            d
        })
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&which, bytes)) = data.split_first() else {
        return;
    };
    let k = which as usize % 3;
    let dir = &folders()[k];
    let ext = ["png", "jpg", "exr"][k];
    std::fs::write(dir.join(format!("tl000 pl000 tv000 pv000.{ext}")), bytes).expect("write");
    let Ok(src) = btf::open(dir) else {
        return;
    };
    let (w, h) = (src.width(), src.height());
    assert!(w > 0 && h > 0 && (w as u64 * h as u64) <= 1 << 26);
    let Ok(slice) = src.decode(0, 0) else {
        return;
    };
    assert_eq!((slice.width(), slice.height()), (w, h));
    if let SliceData::F32(v) = slice.data() {
        assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0));
    }
});
