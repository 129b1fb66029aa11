//! The Bonn UBO2014 `.btf` reader (`btf::Ubo2014File::from_bytes`, the in-memory twin of
//! `Ubo2014File::open`) on arbitrary bytes: never panics, never allocates beyond what the header's
//! sizes, checked against the bytes given, allow, and a file it accepts serves slices of the size
//! it declares.
#![no_main]

use btf::{SliceSource, Ubo2014File};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(file) = Ubo2014File::from_bytes(data, Path::new("fuzz.btf")) else {
        return;
    };
    let (w, h) = (file.width(), file.height());
    assert!(w > 0 && h > 0);
    assert!(!file.lights().is_empty() && !file.views().is_empty());
    if let Ok(slice) = file.decode(0, 0) {
        assert_eq!((slice.width(), slice.height()), (w, h));
    }
});
