//! Regular samples keep whole motifs; stochastic ones still break the repetition; a jittered
//! lattice is near-regular while its jitter is small (DESIGN.md §7).

mod common;

use common::motifs::*;
use roller::correlation_at;
use roller::{AnalysisParams, FeatureImage, LatticeMode, Regularity, TileSet, analyze};

/// Texel (x, y) of the enlargement shows the sample texel the periodic pattern has there: the
/// feature vectors are equal (the pattern is `f` repeated on the `lattice` cosets), so the
/// enlargement is the pattern itself, shifted by where texel (0, 0) reads.
fn is_the_pattern(tiles: &TileSet, f: &FeatureImage, window: i64) -> Result<(), String> {
    let (w, h) = (f.width as i64, f.height as i64);
    let (x0, y0) = tiles.lookup(0, 0);
    for y in -window / 3..window {
        for x in -window / 3..window {
            let (sx, sy) = tiles.lookup(x, y);
            let ex = (x0 as i64 + x).rem_euclid(w) as usize;
            let ey = (y0 as i64 + y).rem_euclid(h) as usize;
            if f.texel(sx as usize, sy as usize) != f.texel(ex, ey) {
                return Err(format!(
                    "texel ({x}, {y}) reads ({sx}, {sy}), the pattern has ({ex}, {ey})"
                ));
            }
        }
    }
    Ok(())
}

/// `sample − enlarged` coordinate is the same modulo (px, py) everywhere in the window: every
/// texel shows the motif texel at its lattice phase, so no seam crosses a motif.
fn phase_is_constant(tiles: &TileSet, p: (i64, i64), window: i64) -> bool {
    let phase = |x: i64, y: i64| {
        let (sx, sy) = tiles.lookup(x, y);
        (
            (sx as i64 - x).rem_euclid(p.0),
            (sy as i64 - y).rem_euclid(p.1),
        )
    };
    let p0 = phase(0, 0);
    (-window / 3..window).all(|y| (-window / 3..window).all(|x| phase(x, y) == p0))
}

#[test]
fn one_motif_per_sample_repeats_exactly() {
    // Large shapes and letters on a fine weave; the sample is one motif and wraps seamlessly.
    let f = motif_features(96, 96, 0.0, 1);
    for tiles in [2u32, 3] {
        let set = analyze(
            &f,
            &AnalysisParams {
                tiles,
                ..Default::default()
            },
        )
        .unwrap();
        let r = set.report();
        assert_eq!(r.lattices.class, Regularity::Regular, "{r:?}");
        let motif = r.lattices.motif.as_ref().expect("motif lattice");
        assert!(motif.whole_sample, "{motif:?}");
        assert!(r.lattices.large_structure >= roller::LARGE_STRUCTURE_MIN);
        // One motif-aligned source whatever was asked: the sample repeats.
        assert_eq!((set.tile_width(), set.colours()), (96, 1));
        is_the_pattern(&set, &f, 300).unwrap();
        assert!(
            (r.repetition - 1.0).abs() < 1e-9,
            "repetition {}",
            r.repetition
        );
        assert!(r.synthesis.contains("whole motifs"), "{}", r.synthesis);
    }
    // Before the regularity analysis (the lattices ignored), the Roller cut the motif.
    let free = analyze(
        &f,
        &AnalysisParams {
            lattice_mode: LatticeMode::Free,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(is_the_pattern(&free, &f, 300).is_err());
    assert!(
        free.report().repetition < 0.6,
        "{}",
        free.report().repetition
    );
}

#[test]
fn motifs_at_half_the_sample_stay_whole() {
    // Exact copies: the enlargement is exactly the periodic pattern.
    let f = motif_features(96, 48, 0.0, 1);
    let set = analyze(&f, &AnalysisParams::default()).unwrap();
    let r = set.report();
    assert_eq!(r.lattices.class, Regularity::Regular);
    let motif = r.lattices.motif.as_ref().unwrap();
    assert_eq!((motif.a, motif.b), ([48, 0], Some([0, 48])), "{motif:?}");
    assert_eq!(set.tile_width() % 48, 0);
    is_the_pattern(&set, &f, 300).unwrap();
    assert!(phase_is_constant(&set, (48, 48), 300));
    // Copies whose fine detail differs: two different copies are used (the fine detail is
    // randomised), every texel at its motif phase (no seam crosses a motif).
    for seed in [1u64, 2, 3] {
        let f = motif_features(96, 48, 0.3, seed);
        let set = analyze(&f, &AnalysisParams::default()).unwrap();
        let r = set.report();
        assert_eq!(r.lattices.class, Regularity::Regular, "seed {seed}");
        assert_eq!(set.colours(), 2, "seed {seed}");
        assert_ne!(r.source_origins[0], r.source_origins[1]);
        assert!(
            phase_is_constant(&set, (48, 48), 300),
            "seed {seed}: a seam crosses a motif"
        );
        assert!(
            r.repetition < 1.0 - 1e-6 && r.repetition > 0.9,
            "seed {seed}: {}",
            r.repetition
        );
    }
}

#[test]
fn a_brick_lattice_not_aligned_with_the_sample_keeps_whole_motifs() {
    let f = brick_features(96, 48);
    let set = analyze(&f, &AnalysisParams::default()).unwrap();
    let r = set.report();
    assert_eq!(r.lattices.class, Regularity::Regular, "{r:?}");
    let motif = r.lattices.motif.as_ref().unwrap();
    // Reduced basis of the brick lattice: (48, 0) and (±24, 48).
    assert_eq!(motif.a, [48, 0], "{motif:?}");
    assert!(
        matches!(motif.b, Some([24, 48]) | Some([-24, 48])),
        "{motif:?}"
    );
    assert_eq!(motif.axis_periods(Some((96, 96))), [Some(48), Some(96)]);
    is_the_pattern(&set, &f, 300).unwrap();
}

#[test]
fn stochastic_samples_still_break_the_repetition() {
    for (name, f) in [
        ("smooth", common::smooth_features(96, 96, 3, 42)),
        ("seamless", seamless_stochastic(96, 5)),
    ] {
        let set = analyze(&f, &AnalysisParams::default()).unwrap();
        let r = set.report();
        assert_eq!(
            r.lattices.class,
            Regularity::Stochastic,
            "{name}: {:?}",
            r.lattices
        );
        assert!(r.lattices.motif.is_none());
        assert!(set.colours() >= 2);
        // Plain repetition correlates exactly at the sample period; the synthesis does not.
        let plain = TileSet::identity(96, 96);
        let window = (192, 192);
        assert!((correlation_at(&plain, &f, (96, 0), window) - 1.0).abs() < 1e-9);
        assert!(r.repetition < 0.6, "{name}: repetition {}", r.repetition);
    }
}

#[test]
fn jittered_lattice_is_near_regular_while_the_jitter_is_small() {
    // Motifs on a 32-texel lattice, each copy displaced by up to ±1 texel and with its own
    // brightness: near-regular; tiles of whole cells, sources at whole-cell shifts refined by
    // at most 2 texels, so every texel keeps its lattice phase within 2 texels.
    let f = jittered_features(96, 32, 1.0, 3);
    let set = analyze(&f, &AnalysisParams::default()).unwrap();
    let r = set.report();
    assert_eq!(
        r.lattices.class,
        Regularity::NearRegular,
        "{:?}",
        r.lattices
    );
    let l = r.lattices.strongest.as_ref().unwrap();
    assert_eq!(l.a, [32, 0], "{l:?}");
    assert_eq!(set.tile_width() % 32, 0);
    let (x0, y0) = set.lookup(0, 0);
    for y in 0..200i64 {
        for x in 0..200i64 {
            let (sx, sy) = set.lookup(x, y);
            let dev = |s: i64, e: i64| {
                let d = (s - e).rem_euclid(32);
                d.min(32 - d)
            };
            assert!(
                dev(sx as i64 - x, x0 as i64) <= 2 && dev(sy as i64 - y, y0 as i64) <= 2,
                "({x}, {y})"
            );
        }
    }
    // Larger jitter than the strokes are wide: no lattice survives; Roller synthesis.
    let f = jittered_features(96, 32, 8.0, 3);
    let set = analyze(&f, &AnalysisParams::default()).unwrap();
    assert_eq!(set.report().lattices.class, Regularity::Stochastic);
    assert!(set.report().repetition < 0.6, "{}", set.report().repetition);
}

#[test]
fn old_caches_stop_matching() {
    // The fingerprint of analysis version 2 (before the regularity analysis) for the same
    // dataset and parameters: a cache written then must not be read now.
    let p = AnalysisParams::default();
    let v2 = format!(
        "roller v2\ndataset d\ntiles {}\ntile_size {}\nseed {}\nmax_seam_ratio {:?}\nseam_band {}\ncandidates {}\n",
        p.tiles, p.tile_size, p.seed, p.max_seam_ratio, p.seam_band, p.candidates
    );
    assert_ne!(
        roller::fingerprint("d", &p),
        roller::hash::fnv1a64(v2.as_bytes())
    );
    let free = AnalysisParams {
        lattice_mode: LatticeMode::Free,
        ..p.clone()
    };
    assert_ne!(
        roller::fingerprint("d", &p),
        roller::fingerprint("d", &free)
    );
}
