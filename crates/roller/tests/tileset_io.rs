//! Tile-set files, fingerprints, identity, determinism and input errors.

mod common;

use roller::{AnalysisParams, FeatureImage, RollerError, TileSet, analyze, fingerprint};

/// A fresh scratch folder, removed on drop.
fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("roller-test-{name}-"))
        .tempdir()
        .unwrap()
}

fn small_set(seed: u64) -> TileSet {
    let f = common::smooth_features(64, 64, 3, 5);
    analyze(
        &f,
        &AnalysisParams {
            seed,
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn save_then_load_round_trips_and_writes_atomically() {
    let scratch = scratch("roundtrip");
    let dir = scratch.path();
    let path = dir.join("tiles.roller");
    let mut set = small_set(3);
    let fp = fingerprint("dataset A", &AnalysisParams::default());
    set.set_fingerprint(fp);
    set.save(&path).unwrap();
    // Only the final file remains: the temporary was renamed, not left behind.
    let names: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("tiles.roller")]);
    let back = TileSet::load(&path, fp).unwrap();
    assert_eq!(back, set);
    for k in -500i64..500 {
        assert_eq!(back.lookup(k * 31, -k * 17), set.lookup(k * 31, -k * 17));
    }
    // Saving again over the file works (rename replaces it).
    set.save(&path).unwrap();
    assert_eq!(TileSet::load(&path, fp).unwrap(), set);
}

#[test]
fn load_rejects_other_fingerprints_and_corrupt_files() {
    let scratch = scratch("reject");
    let dir = scratch.path();
    let path = dir.join("tiles.roller");
    let mut set = small_set(3);
    set.set_fingerprint(42);
    set.save(&path).unwrap();
    match TileSet::load(&path, 43) {
        Err(RollerError::FingerprintMismatch {
            expected, found, ..
        }) => assert_eq!((expected, found), (43, 42)),
        other => panic!("expected a fingerprint mismatch, got {other:?}"),
    }
    let good = std::fs::read(&path).unwrap();
    let corrupt_cases: Vec<(&str, Vec<u8>)> = vec![
        ("flipped body byte", {
            let mut b = good.clone();
            let n = b.len();
            b[n - 3] ^= 0x40;
            b
        }),
        ("truncated", good[..good.len() - 10].to_vec()),
        ("header only", good[..30].to_vec()),
        ("garbage", b"not a tile set at all".to_vec()),
        ("empty", Vec::new()),
    ];
    for (what, bytes) in corrupt_cases {
        std::fs::write(&path, &bytes).unwrap();
        match TileSet::load(&path, 42) {
            Err(e @ RollerError::Corrupt { .. }) => {
                let msg = e.to_string();
                assert!(
                    msg.contains("tiles.roller") && msg.contains("rerun"),
                    "{what}: {msg}"
                );
            }
            other => panic!("{what}: expected Corrupt, got {other:?}"),
        }
    }
    match TileSet::load(&dir.join("missing.roller"), 42) {
        // A missing file is refused by the bounded reader (fileio), naming it.
        Err(RollerError::Input(fileio::InputError::Io { path, .. })) => {
            assert!(path.ends_with("missing.roller"))
        }
        other => panic!("expected an I/O error naming the file, got {other:?}"),
    }
}

#[test]
fn fingerprint_depends_on_dataset_and_every_parameter() {
    let base = AnalysisParams::default();
    let fp = fingerprint("a", &base);
    assert_eq!(fp, fingerprint("a", &base.clone()));
    let variants = [
        AnalysisParams {
            tiles: 3,
            ..base.clone()
        },
        AnalysisParams {
            tile_size: 32,
            ..base.clone()
        },
        AnalysisParams {
            seed: 1,
            ..base.clone()
        },
        AnalysisParams {
            max_seam_ratio: 0.5,
            ..base.clone()
        },
        AnalysisParams {
            seam_band: 3,
            ..base.clone()
        },
        AnalysisParams {
            candidates: 5,
            ..base.clone()
        },
    ];
    let mut all = vec![fp, fingerprint("b", &base)];
    all.extend(variants.iter().map(|p| fingerprint("a", p)));
    let mut unique = all.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), all.len(), "{all:x?}");
}

#[test]
fn analysis_is_deterministic_and_the_seed_only_moves_the_tiling() {
    let (a, b, c) = (small_set(7), small_set(7), small_set(8));
    assert_eq!(a, b);
    assert_eq!(a.tile_width(), c.tile_width());
    for id in 0..a.tile_count() {
        assert!(a.tile_map(id).eq(c.tile_map(id)));
    }
    let differs = (0..400i64).any(|k| a.tile_id(k, -k) != c.tile_id(k, -k));
    assert!(differs, "another seed must give another tiling");
    assert_eq!(a.reseeded(8), c);
}

#[test]
fn identity_repeats_the_sample() {
    let set = TileSet::identity(37, 21);
    assert!(set.is_identity());
    for y in -50i64..50 {
        for x in -80i64..80 {
            assert_eq!(
                set.lookup(x, y),
                (x.rem_euclid(37) as u32, y.rem_euclid(21) as u32)
            );
        }
    }
    let f = common::smooth_features(37, 21, 2, 1);
    let via_analysis = analyze(
        &f,
        &AnalysisParams {
            tiles: 0,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(via_analysis.is_identity());
    assert_eq!(via_analysis.lookup(-1, -1), (36, 20));
    assert!(!small_set(1).is_identity());
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let f = common::smooth_features(64, 64, 3, 5);
    let err = |p: AnalysisParams| analyze(&f, &p).unwrap_err();
    assert!(
        matches!(err(AnalysisParams { tiles: 7, ..Default::default() }), RollerError::InvalidParams(m) if m.contains("--btf-tiles"))
    );
    assert!(
        matches!(err(AnalysisParams { tile_size: 500, ..Default::default() }), RollerError::InvalidParams(m) if m.contains("--btf-tile-size"))
    );
    assert!(matches!(
        err(AnalysisParams {
            tile_size: 3,
            ..Default::default()
        }),
        RollerError::InvalidParams(_)
    ));
    assert!(matches!(
        err(AnalysisParams {
            max_seam_ratio: f64::NAN,
            ..Default::default()
        }),
        RollerError::InvalidParams(_)
    ));
    let tiny = common::smooth_features(12, 12, 1, 5);
    assert!(matches!(
        analyze(
            &tiny,
            &AnalysisParams {
                tiles: 4,
                ..Default::default()
            }
        ),
        Err(RollerError::InvalidParams(_))
    ));
    let broken = FeatureImage {
        width: 10,
        height: 10,
        channels: 2,
        data: vec![0.0; 199],
    };
    assert!(matches!(
        analyze(&broken, &AnalysisParams::default()),
        Err(RollerError::InvalidFeatures(_))
    ));
    let nan = FeatureImage {
        width: 2,
        height: 1,
        channels: 1,
        data: vec![0.0, f32::NAN],
    };
    assert!(matches!(nan.validate(), Err(RollerError::InvalidFeatures(m)) if m.contains("(1, 0)")));
    let huge = FeatureImage {
        width: 2,
        height: 1,
        channels: 1,
        data: vec![0.0, 1e20],
    };
    assert!(matches!(
        huge.validate(),
        Err(RollerError::InvalidFeatures(_))
    ));
    let slices = vec![vec![[1.0f32; 3]; 16], vec![[1.0f32; 3]; 15]];
    assert!(
        matches!(FeatureImage::from_slices(4, 4, &slices, 2), Err(RollerError::InvalidFeatures(m)) if m.contains("slice 1"))
    );
    let none: Vec<Vec<[f32; 3]>> = Vec::new();
    assert!(FeatureImage::from_slices(4, 4, &none, 2).is_err());
    assert!(FeatureImage::from_slices(4, 4, &slices[..1], 0).is_err());
}
