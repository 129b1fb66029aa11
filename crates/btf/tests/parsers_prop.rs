//! Property tests of the two text parsers that read untrusted input: UBO2003 slice names
//! (`btf::parse_name`) and `btf.json` (`Manifest::parse`, which `Manifest::load` uses).
//! The cargo-fuzz targets in `fuzz/` exercise the same entry points for longer.

use btf::manifest::{FORMAT_VERSION, Manifest, ManifestSlice};
use btf::{AzimuthConvention, Encoding, parse_name};
use proptest::prelude::*;
use std::path::Path;

/// An angle as a dataset would write it: zero-padded integer degrees or a shortest-round-trip float.
fn angle_text(range: std::ops::Range<f32>) -> impl Strategy<Value = (f32, String)> {
    let (lo, hi) = (range.start, range.end);
    prop_oneof![
        (lo as i32..hi as i32).prop_map(|d| (d as f32, format!("{d:03}"))),
        (lo..hi).prop_map(|v| (v, format!("{v}"))),
    ]
}

fn key_case(key: &'static str) -> impl Strategy<Value = String> {
    prop_oneof![
        Just(key.to_string()),
        Just(key.to_ascii_uppercase()),
        Just(format!("{}{}", &key[..1].to_ascii_uppercase(), &key[1..])),
    ]
}

/// One or more separators: the folder scanner splits on spaces and underscores.
fn separator() -> impl Strategy<Value = String> {
    prop::collection::vec(prop_oneof![Just(' '), Just('_')], 1..3)
        .prop_map(|v| v.into_iter().collect())
}

prop_compose! {
    fn formatted_name()(
        index in prop::option::of((0u32..100_000, any::<bool>())),
        tl in angle_text(0.0..90.0), pl in angle_text(-360.0..720.0),
        tv in angle_text(0.0..90.0), pv in angle_text(-360.0..720.0),
        keys in (key_case("tl"), key_case("pl"), key_case("tv"), key_case("pv")),
        seps in prop::collection::vec(separator(), 4),
        ext in prop::sample::select(vec!["jpg", "JPG", "jpeg", "png", "PNG", "exr"]),
    ) -> ([f32; 4], String) {
        let mut name = match index {
            Some((i, true)) => format!("{i:05}{}", seps[0]),
            Some((i, false)) => format!("{i}{}", seps[0]),
            None => String::new(),
        };
        name += &format!(
            "{}{}{}{}{}{}{}{}{}{}{}",
            keys.0, tl.1, seps[1], keys.1, pl.1, seps[2], keys.2, tv.1, seps[3], keys.3, pv.1
        );
        name += ".";
        name += ext;
        ([tl.0, pl.0, tv.0, pv.0], name)
    }
}

/// Strings built from the parser's own vocabulary reach far deeper than uniform Unicode.
fn name_like() -> impl Strategy<Value = String> {
    let token = prop_oneof![
        Just("tl".to_string()),
        Just("PL".to_string()),
        Just("tv".to_string()),
        Just("pv".to_string()),
        Just("_".to_string()),
        Just(" ".to_string()),
        Just(".".to_string()),
        Just("-".to_string()),
        Just("e".to_string()),
        Just("inf".to_string()),
        Just("NaN".to_string()),
        "[0-9]{1,4}",
        "\\PC{0,3}",
    ];
    prop::collection::vec(token, 0..16).prop_map(|v| v.concat())
}

proptest! {
    #[test]
    fn slice_names_round_trip((angles, name) in formatted_name()) {
        // The folder scanner hands the parser the file stem.
        let stem = Path::new(&name).file_stem().and_then(|s| s.to_str()).unwrap();
        prop_assert_eq!(parse_name(stem), Some(angles), "name {:?}", name);
    }

    #[test]
    fn slice_name_parser_never_panics(s in prop_oneof![any::<String>(), name_like()]) {
        if let Some(a) = parse_name(&s) {
            prop_assert!(a.iter().all(|v| v.is_finite()), "{:?} gave {:?}", s, a);
            // What it accepts it accepts again from the canonical spelling.
            let canonical = format!("tl{} pl{} tv{} pv{}", a[0], a[1], a[2], a[3]);
            prop_assert_eq!(parse_name(&canonical), Some(a));
        }
    }

    #[test]
    fn a_name_missing_an_angle_is_refused((_, name) in formatted_name(), drop in 0usize..4) {
        let stem = Path::new(&name).file_stem().and_then(|s| s.to_str()).unwrap().to_string();
        let key = ["tl", "pl", "tv", "pv"][drop];
        let kept: Vec<&str> = stem
            .split([' ', '_'])
            .filter(|t| !t.to_ascii_lowercase().starts_with(key))
            .collect();
        prop_assert_eq!(parse_name(&kept.join(" ")), None);
    }
}

fn finite(range: std::ops::Range<f32>) -> impl Strategy<Value = f32> {
    range
}

prop_compose! {
    fn slice_entry()(
        theta_light in 0.0f32..=90.0, phi_light in finite(-720.0..720.0),
        theta_view in 0.0f32..=90.0, phi_view in finite(-720.0..720.0),
        file in "\\PC{0,24}",
        mean in prop::option::of(prop::array::uniform3(0.0f32..=btf::manifest::MAX_MEAN)),
    ) -> ManifestSlice {
        ManifestSlice { theta_light, phi_light, theta_view, phi_view, file, mean }
    }
}

prop_compose! {
    fn valid_manifest()(
        width in 1u32..100_000, height in 1u32..100_000,
        encoding in prop_oneof![
            Just(Encoding::Linear),
            Just(Encoding::Srgb),
            (0.05f32..8.0).prop_map(Encoding::Gamma),
        ],
        offset_deg in finite(-360.0..360.0), mirrored in any::<bool>(),
        sample_size_mm in prop::option::of(prop::array::uniform2(0.01f32..1e4)),
        mean_color in prop::option::of(prop::array::uniform3(0.0f32..=btf::manifest::MAX_MEAN)),
        generator in prop::option::of("\\PC{0,40}"),
        slices in prop::collection::vec(slice_entry(), 1..12),
    ) -> Manifest {
        Manifest {
            format_version: FORMAT_VERSION,
            width,
            height,
            encoding,
            azimuth: AzimuthConvention { offset_deg, mirrored },
            sample_size_mm,
            mean_color,
            generator,
            slices,
        }
    }
}

/// A text edit: delete, insert or overwrite a span (byte positions snapped to char boundaries).
#[derive(Debug, Clone)]
enum Edit {
    Delete(usize, usize),
    Insert(usize, String),
    Replace(usize, usize, String),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    // Fragments that keep the text JSON-like, so edits land inside the schema checks too.
    let fragment = prop_oneof![
        Just("null".to_string()),
        Just("-1".to_string()),
        Just("1e300".to_string()),
        Just("-1e39".to_string()),
        Just("4294967296".to_string()),
        Just("0".to_string()),
        Just("[]".to_string()),
        Just("{}".to_string()),
        Just("\"gamma(0)\"".to_string()),
        Just("\"".to_string()),
        Just(",".to_string()),
        "-?[0-9]{1,6}(\\.[0-9]{1,4})?(e-?[0-9]{1,3})?",
        "\\PC{0,6}",
    ];
    prop_oneof![
        (any::<usize>(), 0usize..16).prop_map(|(a, n)| Edit::Delete(a, n)),
        (any::<usize>(), fragment.clone()).prop_map(|(a, s)| Edit::Insert(a, s)),
        (any::<usize>(), 0usize..12, fragment).prop_map(|(a, n, s)| Edit::Replace(a, n, s)),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn boundary(s: &str, at: usize) -> usize {
    let mut at = at % (s.len() + 1);
    while !s.is_char_boundary(at) {
        at -= 1;
    }
    at
}

fn apply(text: &mut String, e: &Edit) {
    match e {
        Edit::Delete(a, n) => {
            let a = boundary(text, *a);
            let b = boundary(text, a + n);
            text.replace_range(a..b.max(a), "");
        }
        Edit::Insert(a, s) => {
            let a = boundary(text, *a);
            text.insert_str(a, s);
        }
        Edit::Replace(a, n, s) => {
            let a = boundary(text, *a);
            let b = boundary(text, a + n).max(a);
            text.replace_range(a..b, s);
        }
        Edit::Truncate(a) => {
            let a = boundary(text, *a);
            text.truncate(a);
        }
    }
}

/// What every manifest `parse` accepts must satisfy, and what it must do to read back.
fn check_accepted(m: &Manifest, path: &Path) -> Result<(), TestCaseError> {
    prop_assert_eq!(m.format_version, FORMAT_VERSION);
    prop_assert!(m.width > 0 && m.height > 0);
    prop_assert!(!m.slices.is_empty());
    for s in &m.slices {
        prop_assert!((0.0..=90.0).contains(&s.theta_light));
        prop_assert!((0.0..=90.0).contains(&s.theta_view));
    }
    let text = serde_json::to_string_pretty(m).unwrap();
    let back = Manifest::parse(&text, path);
    prop_assert!(
        back.is_ok(),
        "accepted manifest does not read back: {:?}\n{}",
        back,
        text
    );
    prop_assert_eq!(&back.unwrap(), m);
    Ok(())
}

proptest! {
    #[test]
    fn manifests_round_trip(m in valid_manifest()) {
        let path = Path::new("data/btf.json");
        let text = serde_json::to_string_pretty(&m).unwrap();
        let back = Manifest::parse(&text, path);
        prop_assert!(back.is_ok(), "{:?}\n{}", back, text);
        prop_assert_eq!(back.unwrap(), m.clone());
        // Compact JSON too: nothing depends on the writer's layout.
        prop_assert_eq!(Manifest::parse(&serde_json::to_string(&m).unwrap(), path).unwrap(), m);
    }

    #[test]
    fn mutated_manifests_are_refused_or_consistent(
        m in valid_manifest(),
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        let path = Path::new("data/btf.json");
        let mut text = serde_json::to_string_pretty(&m).unwrap();
        for e in &edits {
            apply(&mut text, e);
        }
        match Manifest::parse(&text, path) {
            Ok(got) => check_accepted(&got, path)?,
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains("data/btf.json"), "error does not name the file: {}", msg);
            }
        }
    }

    #[test]
    fn random_text_never_panics(s in any::<String>()) {
        let path = Path::new("x/btf.json");
        if let Ok(m) = Manifest::parse(&s, path) {
            check_accepted(&m, path)?;
        }
    }
}

#[test]
fn save_then_load_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("btf.json");
    let m = Manifest {
        format_version: FORMAT_VERSION,
        width: 3,
        height: 2,
        encoding: Encoding::Gamma(2.2),
        azimuth: AzimuthConvention::GEOMETRIC,
        sample_size_mm: Some([10.0, 7.5]),
        mean_color: None,
        generator: Some("a \"quoted\" generator\n".into()),
        slices: vec![ManifestSlice {
            theta_light: 15.0,
            phi_light: 345.5,
            theta_view: 0.0,
            phi_view: 0.0,
            file: "tv000_pv000/00001 tl015 pl345.5 tv000 pv000.jpg".into(),
            mean: Some([0.25, 0.5, 1.0]),
        }],
    };
    m.save(&path).unwrap();
    let back = Manifest::load(&path);
    assert_eq!(back.unwrap(), m);
    // The write left no temporary beside the manifest.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}
