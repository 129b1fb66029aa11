//! Whatever the sample, the analysis either succeeds with a valid tile set or returns an
//! error; it never panics, and every lookup lands inside the sample.

mod common;

use proptest::prelude::*;
use roller::{AnalysisParams, FeatureImage, RollerError, analyze};

fn sample(kind: u8, w: usize, h: usize, c: usize, seed: u64) -> FeatureImage {
    match kind % 4 {
        0 => FeatureImage::new(w, h, c, vec![0.25; w * h * c]).unwrap(),
        1 => common::periodic_features(w, h, 3 + (seed % 9) as usize, c, seed),
        2 => common::smooth_features(w, h, c, seed),
        _ => FeatureImage::new(
            w,
            h,
            c,
            (0..w * h * c)
                .map(|k| common::noise(seed, k as u64) * 1e6)
                .collect(),
        )
        .unwrap(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    #[test]
    fn analysis_never_panics_and_lookups_stay_inside(
        kind in any::<u8>(),
        w in 10usize..90,
        h in 10usize..90,
        c in 1usize..4,
        tiles in 0u32..=3,
        tile_size in prop_oneof![Just(0u32), 8u32..40],
        seed in any::<u64>(),
    ) {
        let f = sample(kind, w, h, c, seed);
        let params = AnalysisParams { tiles, tile_size, seed, ..Default::default() };
        match analyze(&f, &params) {
            Ok(set) => {
                let (sw, sh) = set.sample_size();
                prop_assert_eq!((sw as usize, sh as usize), (w, h));
                // A regular sample may have fewer motif copies than sources asked for.
                prop_assert!(set.colours() <= tiles.max(1));
                let count = if set.colours() == 1 { 1 } else { (set.colours() as usize).pow(4) };
                prop_assert_eq!(set.tile_count(), count);
                if set.colours() < tiles {
                    prop_assert_eq!(set.report().lattices.class, roller::Regularity::Regular);
                }
                if tiles > 0 && tile_size > 0 {
                    prop_assert_eq!(set.tile_width(), tile_size);
                }
                prop_assert!(set.report().seam_cost.is_finite() && set.report().seam_cost >= 0.0);
                for k in 0..400i64 {
                    let (x, y) = (k * 7919 - 1_000_000, -k * 104_729 + 3);
                    let (sx, sy) = set.lookup(x, y);
                    prop_assert!((sx as usize) < w && (sy as usize) < h);
                }
            }
            Err(RollerError::InvalidParams(msg)) => {
                prop_assert!(tiles > 0, "identity cannot fail: {}", msg);
                prop_assert!(msg.contains("--btf-tiles") || msg.contains("--btf-tile-size"), "{}", msg);
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}
