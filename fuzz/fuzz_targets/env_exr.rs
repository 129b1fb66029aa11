//! The `--env` EXR reader (`tracer::env::LatLongMap::from_exr_bytes`, the in-memory twin of
//! `from_exr`) on arbitrary bytes: never panics, never allocates beyond the header limits, and a
//! map it accepts holds only finite, non-negative radiance of the size its header declared.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use tracer::env::Environment;

fuzz_target!(|data: &[u8]| {
    let Ok(map) = tracer::env::LatLongMap::from_exr_bytes(data, Path::new("fuzz.exr")) else {
        return;
    };
    let env = Environment::LatLong(Box::new(map));
    // Every lookup of an accepted map is finite and non-negative.
    for d in [glam::Vec3::Y, glam::Vec3::NEG_Y, glam::Vec3::X, glam::Vec3::NEG_Z] {
        let le = env.le(d);
        assert!(le.is_finite() && le.min_element() >= 0.0, "{le}");
    }
    // Importance sampling of an accepted map gives finite densities.
    if let Some(s) = env.sample(glam::Vec2::new(0.3, 0.7)) {
        assert!(s.pdf.is_finite() && s.pdf >= 0.0, "{}", s.pdf);
    }
});
