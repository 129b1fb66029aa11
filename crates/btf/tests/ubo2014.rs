//! The Bonn `.btf` reader on files the tests build byte by byte (`common/bonn.rs`): every
//! signature, meta data version, scalar size, both layouts of U, rotations present and absent,
//! every colour model against btflib's closed-form decode; and bad files (truncated anywhere,
//! overflowing counts, sizes that disagree, NaN factors, formats we do not read) give an error
//! naming the file and the problem, never a panic or a large allocation.

#[path = "common/bonn.rs"]
mod bonn;

use bonn::{Spec, build, decode};
use btf::{Btf, BtfError, BtfOptions, SliceSource, Ubo2014File};
use glam::Vec3;
use proptest::prelude::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

/// Tracks the largest single allocation, to show that no claimed size is allocated unchecked.
struct Counting;
thread_local! {
    // Per thread: the test harness runs other tests (proptests with large valid files) beside
    // the one that checks, and a global record saw their allocations. The reader is
    // single-threaded, so the checking thread's record holds all of its allocations.
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}
fn record(size: usize) {
    // `try_with`: allocations during thread teardown, after the slot is gone, are not recorded.
    let _ = LARGEST.try_with(|l| l.set(l.get().max(size)));
}
// SAFETY: forwards to the system allocator; only records sizes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        record(l.size());
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        record(n);
        // SAFETY: as above.
        unsafe { System.realloc(p, l, n) }
    }
}
#[global_allocator]
static ALLOC: Counting = Counting;

const NAME: &str = "sample.btf";

fn open(bytes: &[u8]) -> Result<Ubo2014File, BtfError> {
    Ubo2014File::from_bytes(bytes, Path::new(NAME))
}

/// Every texel of every slice equals the closed-form decode (f32 against f64).
fn assert_decodes(s: &Spec) {
    let built = build(s);
    let f = open(&built.bytes).unwrap_or_else(|e| panic!("{s:?}: {e}"));
    assert_eq!(f.lights().len(), s.lights.len());
    assert_eq!(f.views().len(), s.views.len());
    assert_eq!((f.width(), f.height()), (s.width, s.height));
    let fac = f.factors();
    for l in 0..s.lights.len() {
        for v in 0..s.views.len() {
            let slice = f.decode(l as u32, v as u32).unwrap();
            for y in 0..s.height as usize {
                for x in 0..s.width as usize {
                    let want = decode(s, &built, l, v, x, y);
                    let got = fac.texel(l as u32, v as u32, x as u32, y as u32);
                    let row0 = slice.texel(x as u32, y as u32);
                    for c in 0..3 {
                        let tol = 2e-5 * want[c].abs().max(1.0);
                        assert!(
                            (got[c] as f64 - want[c]).abs() <= tol,
                            "{} v{} size {} swapped {} model {}: texel ({x},{y}) of ({l},{v}) channel {c}: {} vs {}",
                            s.sig,
                            s.meta_version,
                            s.scalar,
                            s.swapped,
                            s.model,
                            got[c],
                            want[c]
                        );
                        assert_eq!(row0[c], got[c], "the expanded slice is the texel decode");
                    }
                }
            }
        }
    }
    // Directions are the file's.
    for (d, &(t, p)) in f.lights().directions().iter().zip(&s.lights) {
        let want = Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
        assert!((*d - want).length() < 1e-5, "light {d} vs {want}");
    }
}

#[test]
fn every_signature_version_scalar_size_and_layout_decodes_in_closed_form() {
    for sig in ["!DFMF08FCR", "!FMF12FCER", "!FMF06FCR", "!FMF06FC"] {
        for meta_version in 1..=4 {
            for scalar in [2u8, 4, 8] {
                for swapped in [false, true] {
                    let s = Spec {
                        sig,
                        meta_version,
                        scalar,
                        swapped,
                        seed: meta_version as u64 * 10 + scalar as u64,
                        ..Spec::default()
                    };
                    assert_decodes(&s);
                }
            }
        }
    }
}

#[test]
fn rotations_present_absent_and_empty() {
    for (sig, rotations) in [
        ("!DFMF08FCR", 0),
        ("!DFMF08FCR", 3),
        ("!FMF06FCR", 1),
        ("!FMF06FC", 5),
    ] {
        let s = Spec {
            sig,
            rotations,
            ..Spec::default()
        };
        let f = open(&build(&s).bytes).unwrap();
        let want = if sig.ends_with('R') {
            rotations as usize
        } else {
            0
        };
        assert_eq!(f.rotation_count(), want, "{sig}");
        assert_decodes(&s);
    }
}

#[test]
fn every_colour_model_matches_btflib() {
    for model in [0, 1, 3, 4, 9, 10, 11, 12] {
        for cosine_flag in [false, true] {
            let s = Spec {
                model,
                cosine_flag,
                seed: 100 + model as u64,
                ..Spec::default()
            };
            assert_decodes(&s);
            let f = open(&build(&s).bytes).unwrap();
            assert_eq!(f.factors().color_model().code(), model);
        }
    }
}

#[test]
fn fmf_header_versions_and_dynamic_range_reduction() {
    for fmf_version in 0..=2u8 {
        for drr in [0u32, 1] {
            let s = Spec {
                sig: "!FMF12FCER",
                fmf_version,
                drr,
                ..Spec::default()
            };
            assert_decodes(&s);
            let f = open(&build(&s).bytes).unwrap();
            let log = fmf_version >= 1 && drr != 0;
            assert_eq!(f.factors().color_model().code(), if log { 12 } else { 0 });
            assert_eq!(f.height_map().is_some(), fmf_version >= 2);
        }
    }
    let s = Spec {
        sig: "!FMF12FCER",
        fmf_version: 3,
        ..Spec::default()
    };
    expect_error(&build(&s).bytes, "FMF header version 3");
}

/// The error names the file and contains `what`; nothing large was allocated.
fn expect_error(bytes: &[u8], what: &str) {
    LARGEST.with(|l| l.set(0));
    let e = match open(bytes) {
        Ok(_) => panic!("a bad file was read (expected \"{what}\")"),
        Err(e) => e.to_string(),
    };
    assert!(e.starts_with(NAME), "the error names the file: {e}");
    assert!(e.contains(what), "expected \"{what}\" in: {e}");
    let largest = LARGEST.with(Cell::get);
    assert!(
        largest < 1 << 20,
        "allocated {largest} bytes for a bad file: {e}"
    );
}

#[test]
fn truncation_anywhere_is_an_error_naming_the_file() {
    for s in [
        Spec::default(),
        Spec {
            sig: "!FMF12FCER",
            ..Spec::default()
        },
        Spec {
            sig: "!FMF06FC",
            meta_version: 1,
            scalar: 2,
            ..Spec::default()
        },
    ] {
        let built = build(&s);
        let n = built.bytes.len();
        for cut in 0..n {
            let e = open(&built.bytes[..cut])
                .err()
                .unwrap_or_else(|| panic!("{}: a file cut at {cut} of {n} bytes was read", s.sig));
            let m = e.to_string();
            assert!(m.starts_with(NAME), "{m}");
            if cut >= 10 {
                assert!(m.contains("truncated"), "cut at {cut}: {m}");
            }
        }
        // Every section named in the message's offset lies in the file.
        assert!(open(&built.bytes).is_ok());
    }
}

fn patch_u32(bytes: &mut [u8], at: usize, v: u32) {
    bytes[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn overflowing_and_oversized_counts_are_errors_without_allocation() {
    let s = Spec::default();
    let built = build(&s);
    let meta = built.section("meta");
    let sampling = built.section("sampling");
    let rot = built.section("rotations");
    let ch0 = built.section("channel 0");
    // (offset, value, expected words)
    let cases: Vec<(usize, u32, &str)> = vec![
        (sampling, u32::MAX, "truncated: the view directions"),
        (
            sampling + 12,
            u32::MAX,
            "truncated: view 0: light directions",
        ),
        (rot, u32::MAX, "truncated: the rotations block"),
        (ch0 + 1, u32::MAX, "truncated: channel 0: S, U and S·Vᵀ"),
        (ch0 + 5, 7, "channel 0: U has 7 rows"),
        (
            ch0 + 9,
            1 << 30,
            "channel 0: U has 20 rows and S·Vᵀ 1073741824",
        ),
        (meta, 1 << 31, "truncated: the meta data block"),
        (meta, 20, "the meta data block says it is 20 bytes"),
        (meta + 4, 9, "meta data version 9"),
    ];
    for (at, v, what) in cases {
        let mut b = built.bytes.clone();
        patch_u32(&mut b, at, v);
        expect_error(&b, what);
    }
    // The XML length (version 4: after version, 3 × 80 text, ppmm, 3 scales, cosine flag).
    let xml = meta + 8 + 240 + 16 + 4;
    let mut b = built.bytes.clone();
    patch_u32(&mut b, xml, u32::MAX - 3);
    expect_error(&b, "truncated: the XML block");
    // The channel count (after the XML).
    let mut b = built.bytes.clone();
    patch_u32(&mut b, xml + 4 + s.xml.len(), u32::MAX);
    expect_error(&b, "truncated: the channel names");
    // A claimed component count whose byte size overflows u64 arithmetic is caught.
    let mut b = built.bytes.clone();
    patch_u32(&mut b, ch0 + 1, u32::MAX);
    patch_u32(&mut b, ch0 + 5, 20);
    expect_error(&b, "channel 0");
    // Zero views, zero lights, zero components, an empty texture.
    let mut b = built.bytes.clone();
    patch_u32(&mut b, sampling, 0);
    expect_error(&b, "0 view directions");
    let mut b = built.bytes.clone();
    patch_u32(&mut b, ch0 + 1, 0);
    expect_error(&b, "0 components");
    let mut b = built.bytes.clone();
    patch_u32(&mut b, built.section("size"), 0);
    expect_error(&b, "is empty");
    // A scalar size Bonn does not use.
    let mut b = built.bytes.clone();
    b[ch0] = 3;
    expect_error(&b, "scalar size 3");
    // A colour model we do not decode.
    let mut b = built.bytes.clone();
    patch_u32(&mut b, built.section("body") + 4, 2);
    expect_error(&b, "colour model 2");
    // Views with different light counts.
    let mut s2 = Spec::default();
    s2.views.truncate(2);
    let b2 = build(&s2);
    let mut b = b2.bytes.clone();
    let second_view_lights = b2.section("sampling") + 4 + 12 + 8 * s2.lights.len() + 8;
    patch_u32(&mut b, second_view_lights, 4);
    expect_error(&b, "view 1 has 4 lights but view 0 has 5");
}

#[test]
fn non_finite_factors_are_errors() {
    for (scalar, nan) in [
        (2u8, half::f16::NAN.to_le_bytes().to_vec()),
        (4, f32::NAN.to_le_bytes().to_vec()),
        (8, f64::INFINITY.to_le_bytes().to_vec()),
    ] {
        let s = Spec {
            scalar,
            ..Spec::default()
        };
        let built = build(&s);
        // Channel 1's U, row 0, column 1 (after S of k[1] scalars).
        let at = built.section("matrices 1") + (s.k[1] + 1) * scalar as usize;
        let mut b = built.bytes.clone();
        b[at..at + scalar as usize].copy_from_slice(&nan);
        expect_error(&b, "channel 1: U: value");
        expect_error(&b, "row 0, column 1 is not finite");
    }
    // A NaN direction.
    let built = build(&Spec::default());
    let mut b = built.bytes.clone();
    let at = built.section("sampling") + 4;
    b[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    expect_error(&b, "view 0: (θ, φ)");
}

#[test]
fn formats_we_do_not_read_are_named() {
    let mut b = b"!BDIF06R2!".to_vec();
    b.extend_from_slice(&[0; 64]);
    expect_error(&b, "BDI format");
    for sig in ["!PVF06FCR", "!PVF06FC"] {
        let mut b = sig.as_bytes().to_vec();
        b.extend_from_slice(&[0; 64]);
        expect_error(&b, "PVF format");
    }
    expect_error(b"\x89PNG\r\n\x1a\n....", "not a Bonn BTF file");
    expect_error(b"", "the file is empty");
}

/// Through the dataset interface: a file on disk opens with `btf::dataset::open` and
/// `Btf::open`; a `.btf.json` sidecar sets the azimuth convention.
#[test]
fn files_open_through_the_dataset_interface_with_a_sidecar() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    let path = dir.join("m.btf");
    let s = Spec::default();
    std::fs::write(&path, build(&s).bytes).unwrap();
    let src = btf::open(&path).unwrap();
    assert!(src.format_name().contains("DFMF"), "{}", src.format_name());
    assert_eq!(src.convention(), btf::AzimuthConvention::BONN);
    let b = Btf::open(&path, BtfOptions::default()).unwrap();
    assert!(b.cache().is_none() && b.factors().is_some());
    std::fs::write(
        dir.join("m.btf.json"),
        r#"{"azimuth": {"offset_deg": 0, "mirrored": false}}"#,
    )
    .unwrap();
    let src = btf::open(&path).unwrap();
    assert_eq!(src.convention(), btf::AzimuthConvention::GEOMETRIC);
    std::fs::write(dir.join("m.btf.json"), r#"{"azimuth": 3}"#).unwrap();
    let e = btf::open(&path).err().unwrap().to_string();
    assert!(e.contains("m.btf.json") && e.contains("azimuth"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Evaluation from the factors (blend first for linear models, decode per pair and tap
    /// for log models) equals Σ w_pair · b_tap · decode(pair, tap), for random weights, texels
    /// and files.
    #[test]
    fn evaluation_is_the_weighted_sum_of_decoded_texels(
        model in prop::sample::select(vec![0, 1, 3, 4, 9, 10, 11, 12]),
        cosine_flag in any::<bool>(),
        swapped in any::<bool>(),
        fmf in any::<bool>(),
        seed in 0u64..1000,
        pairs in prop::collection::vec((0u32..5, 0u32..4, 0.0f32..1.0), 1..=9),
        texels in prop::array::uniform4((0u32..6, 0u32..5)),
        b in prop::array::uniform4(0.0f32..1.0),
    ) {
        let s = Spec {
            sig: if fmf { "!FMF12FCER" } else { "!DFMF08FCR" },
            model,
            drr: (model >= 9) as u32,
            cosine_flag,
            swapped,
            seed,
            ..Spec::default()
        };
        let built = build(&s);
        let f = open(&built.bytes).unwrap();
        let got = f.factors().eval(&pairs, &texels, &b);
        let mut want = [0f64; 3];
        for &(l, v, w) in &pairs {
            for (&(x, y), &bw) in texels.iter().zip(&b) {
                let d = decode(&s, &built, l as usize, v as usize, (x % s.width) as usize, (y % s.height) as usize);
                for c in 0..3 {
                    want[c] += w as f64 * bw as f64 * d[c];
                }
            }
        }
        for c in 0..3 {
            prop_assert!((got[c] as f64 - want[c]).abs() <= 1e-4 * want[c].abs().max(1.0),
                "channel {c}: {} vs {}", got[c], want[c]);
        }
    }
}
