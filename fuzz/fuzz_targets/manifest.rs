//! The `btf.json` reader on arbitrary text: never panics; a manifest it accepts passes its own
//! checks and reads back unchanged from what `Manifest::save` writes.
#![no_main]

use btf::manifest::Manifest;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz/btf.json");
    let Ok(m) = Manifest::parse(text, path) else {
        return;
    };
    assert!(m.width > 0 && m.height > 0 && !m.slices.is_empty());
    for s in &m.slices {
        assert!((0.0..=90.0).contains(&s.theta_light) && (0.0..=90.0).contains(&s.theta_view));
    }
    // The same serialisation as `Manifest::save`, without the file.
    let again = serde_json::to_string_pretty(&m).expect("a manifest serialises");
    let back = Manifest::parse(&again, path)
        .unwrap_or_else(|e| panic!("an accepted manifest does not read back: {e}\n{again}"));
    assert_eq!(back, m);
});
