//! The UBO2003 slice-name parser on arbitrary file stems: never panics, and what it accepts
//! is four finite angles that survive a round trip through the canonical name.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(stem) = std::str::from_utf8(data) else {
        return;
    };
    if let Some(a) = btf::parse_name(stem) {
        assert!(a.iter().all(|v| v.is_finite()), "{stem:?} gave {a:?}");
        // `{}` on f32 prints the shortest text that parses back to the same value.
        let name = format!("tl{} pl{} tv{} pv{}", a[0], a[1], a[2], a[3]);
        assert_eq!(btf::parse_name(&name), Some(a), "{stem:?} -> {name:?}");
    }
});
