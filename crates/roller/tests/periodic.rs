//! An exactly periodic sample must give zero cut cost, a tile size that spans whole periods,
//! and (with one tile) an output that is the periodic texture itself.

mod common;

use proptest::prelude::*;
use roller::{AnalysisParams, analyze};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn periodic_input_gives_zero_cost_and_multiple_of_period(p in 5usize..=12, seed in any::<u64>(), tiles in 1u32..=2) {
        let f = common::periodic_features(96, 96, p, 3, seed);
        let set = analyze(&f, &AnalysisParams { tiles, seed, ..Default::default() }).unwrap();
        let r = set.report();
        prop_assert_eq!(r.period, [Some(p as u32), Some(p as u32)]);
        prop_assert_eq!(r.seam_cost, 0.0);
        prop_assert!(r.source_costs.iter().all(|&q| q == 0.0));
        prop_assert_eq!(set.tile_width() as usize % p, 0, "tile {} not a multiple of {}", set.tile_width(), p);
        if tiles == 1 {
            // One toroidal tile repeated = the periodic texture, up to a translation.
            let (x0, y0) = set.lookup(0, 0);
            for y in -40i64..40 {
                for x in -40i64..40 {
                    let s = set.lookup(x, y);
                    let ex = (x0 as i64 + x).rem_euclid(p as i64) as usize;
                    let ey = (y0 as i64 + y).rem_euclid(p as i64) as usize;
                    prop_assert_eq!(f.texel(s.0 as usize, s.1 as usize), f.texel(ex, ey));
                }
            }
        }
    }
}

#[test]
fn explicit_tile_size_that_is_not_a_multiple_costs_something() {
    // The test above cannot pass by accident: an off-period size has a visible cut.
    let f = common::periodic_features(96, 96, 8, 3, 5);
    let set = analyze(
        &f,
        &AnalysisParams {
            tiles: 1,
            tile_size: 21,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(set.tile_width(), 21);
    assert!(set.report().seam_cost > 0.05, "{}", set.report().seam_cost);
}
