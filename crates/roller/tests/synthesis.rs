//! Properties of the O(1) corner-tile synthesis: shared corners always agree, the tile id map
//! is a bijection onto the complete set, ids are uniform and not periodic, tile edges show no
//! discontinuity that the cuts do not explain, slices share one map, statistics are kept.

mod common;

use std::sync::OnceLock;

use proptest::prelude::*;
use roller::{AnalysisParams, FeatureImage, TileSet, analyze, render_preview};
use roller::{corners_of, id_of};

/// One analysed smooth sample per colour count, shared by the tests (analysis is the slow part).
fn analysed(colours: u32) -> &'static (FeatureImage, TileSet) {
    static SETS: [OnceLock<(FeatureImage, TileSet)>; 4] = [
        OnceLock::new(),
        OnceLock::new(),
        OnceLock::new(),
        OnceLock::new(),
    ];
    SETS[colours as usize - 1].get_or_init(|| {
        let f = common::smooth_features(96, 96, 3, 42);
        let set = analyze(
            &f,
            &AnalysisParams {
                tiles: colours,
                seed: 9,
                ..Default::default()
            },
        )
        .unwrap();
        (f, set)
    })
}

fn with_seed(set: &TileSet, seed: u64) -> TileSet {
    set.reseeded(seed)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Tile (i, j) and its right and lower neighbours agree on their shared corners, for random
    /// windows anywhere (negative included) and random seeds; and `lookup` reads exactly the map
    /// of the hashed tile at the local texel.
    #[test]
    fn shared_corners_always_match(i0 in -1_000_000_000i64..1_000_000_000, j0 in -1_000_000_000i64..1_000_000_000, seed in any::<u64>(), colours in 2u32..=3) {
        let set = with_seed(&analysed(colours).1, seed);
        let c = colours as usize;
        let t = set.tile_width() as i64;
        for dj in 0..12i64 {
            for di in 0..12i64 {
                let (i, j) = (i0 + di - 6, j0 + dj - 6);
                let [nw, ne, sw, se] = corners_of(set.tile_id(i, j), c);
                let right = corners_of(set.tile_id(i + 1, j), c);
                let below = corners_of(set.tile_id(i, j + 1), c);
                prop_assert_eq!((ne, se), (right[0], right[2]));
                prop_assert_eq!((sw, se), (below[0], below[1]));
                prop_assert_eq!(nw as u32, set.corner_colour(i, j));
                // lookup = map of the hashed tile at the local texel, for a texel of this tile.
                let lx = (di * 7 + dj) % t;
                let ly = (dj * 5 + di) % t;
                let map: Vec<(u32, u32)> = set.tile_map(set.tile_id(i, j)).collect();
                prop_assert_eq!(set.lookup(i * t + lx, j * t + ly), map[(ly * t + lx) as usize]);
            }
        }
    }

    /// `lookup_quad` is the four single lookups, inside tiles and across their edges and corners.
    #[test]
    fn lookup_quad_is_four_lookups(x0 in -1_000_000_000i64..1_000_000_000, y0 in -1_000_000_000i64..1_000_000_000, seed in any::<u64>(), colours in 1u32..=3) {
        let set = with_seed(&analysed(colours).1, seed);
        let t = set.tile_width() as i64;
        let (x0, y0) = (x0 - x0.rem_euclid(t), y0 - y0.rem_euclid(t));
        for dy in -2..t + 2 {
            for dx in [-2, -1, 0, 1, t / 2, t - 2, t - 1, t, t + 1] {
                let (x, y) = (x0 + dx, y0 + dy);
                let want = [set.lookup(x, y), set.lookup(x + 1, y), set.lookup(x, y + 1), set.lookup(x + 1, y + 1)];
                prop_assert_eq!(set.lookup_quad(x, y), want);
            }
        }
    }
}

#[test]
fn tile_id_is_a_bijection_onto_the_complete_set() {
    for colours in 2u32..=4 {
        let set = &analysed(colours).1;
        let c = colours as usize;
        assert_eq!(set.tile_count(), c.pow(4));
        // id ↔ corner colours is a bijection onto 0..C⁴ ...
        let mut ids = Vec::new();
        for nw in 0..c {
            for ne in 0..c {
                for sw in 0..c {
                    for se in 0..c {
                        let id = id_of(nw, ne, sw, se, c);
                        assert_eq!(corners_of(id, c), [nw, ne, sw, se]);
                        ids.push(id);
                    }
                }
            }
        }
        ids.sort_unstable();
        assert_eq!(ids, (0..c.pow(4)).collect::<Vec<_>>());
        // ... the hashed tiling uses exactly that encoding and reaches every id ...
        let mut used = vec![false; c.pow(4)];
        for j in -60i64..60 {
            for i in -60i64..60 {
                let k = [
                    set.corner_colour(i, j),
                    set.corner_colour(i + 1, j),
                    set.corner_colour(i, j + 1),
                    set.corner_colour(i + 1, j + 1),
                ]
                .map(|v| v as usize);
                let id = set.tile_id(i, j);
                assert_eq!(id, id_of(k[0], k[1], k[2], k[3], c));
                used[id] = true;
            }
        }
        assert!(
            used.iter().all(|&u| u),
            "colours {colours}: some tile never used"
        );
        // ... and every id has a full map into the sample.
        let (sw, sh) = set.sample_size();
        let n = (set.tile_width() * set.tile_height()) as usize;
        for id in 0..c.pow(4) {
            let map: Vec<_> = set.tile_map(id).collect();
            assert_eq!(map.len(), n);
            assert!(map.iter().all(|&(x, y)| x < sw && y < sh));
        }
    }
}

/// χ² of tile ids over 200×200 tiles against the uniform distribution (15 degrees of freedom
/// for 16 tiles; 99.9 % quantile 37.70), for several seeds; corner colours ≈ 1/C.
#[test]
fn tile_ids_are_uniform() {
    let base = &analysed(2).1;
    for seed in [0u64, 1, 2, 3, 0xdead_beef, u64::MAX] {
        let set = with_seed(base, seed);
        let mut counts = [0u64; 16];
        let mut ones = 0u64;
        for j in -100i64..100 {
            for i in -100i64..100 {
                counts[set.tile_id(i, j)] += 1;
                ones += set.corner_colour(i, j) as u64;
            }
        }
        let expected = 40_000.0 / 16.0;
        let chi2: f64 = counts
            .iter()
            .map(|&n| (n as f64 - expected).powi(2) / expected)
            .sum();
        assert!(chi2 < 37.70, "seed {seed}: χ² = {chi2}, counts {counts:?}");
        let frac = ones as f64 / 40_000.0;
        assert!(
            (frac - 0.5).abs() < 0.02,
            "seed {seed}: colour 1 fraction {frac}"
        );
    }
}

/// Repetition score R(d) = P[id(c) = id(c + d)] for every shift 0 < |d|∞ ≤ 32 stays near the
/// 1/16 of independent uniform ids, while a single periodic tile gives 1.
#[test]
fn tile_ids_do_not_repeat_periodically() {
    let set = &analysed(2).1;
    let n = 160i64;
    let ids: Vec<usize> = (0..n * n)
        .map(|k| set.tile_id(k % n - 3000, k / n + 7000))
        .collect();
    let mut worst: f64 = 0.0;
    for dy in -32i64..=32 {
        for dx in -32i64..=32 {
            if dx == 0 && dy == 0 {
                continue;
            }
            let (mut same, mut total) = (0u64, 0u64);
            for y in 32..n - 32 {
                for x in 32..n - 32 {
                    total += 1;
                    if ids[(y * n + x) as usize] == ids[((y + dy) * n + x + dx) as usize] {
                        same += 1;
                    }
                }
            }
            let r = same as f64 / total as f64;
            worst = worst.max(r);
        }
    }
    // Neighbours share corners, which makes R(±1, 0) larger than 1/16 (two equal corners of
    // four), but nothing approaches the 1 of periodic repetition.
    assert!(worst < 0.2, "max R(d) = {worst}");
    let periodic = &analysed(1).1;
    assert_eq!(periodic.tile_id(5, 5), periodic.tile_id(6, 5));
}

/// Feature jump between output texels p and q, through the tile set.
fn jump(f: &FeatureImage, set: &TileSet, p: (i64, i64), q: (i64, i64)) -> f32 {
    common::d2(f, set.lookup(p.0, p.1), set.lookup(q.0, q.1))
}

/// Across tile edges, every jump is bounded by what the cuts explain: by the triangle
/// inequality a texel pair across a cut differs by at most √(natural step) + √(cut cost) per
/// cut it crosses (two where cuts meet), and on average tile edges look like the interior.
/// The same window tiled with plain crops of the sample (no cuts) breaks both bounds.
#[test]
fn no_unexplained_discontinuity_across_tile_edges() {
    let (f, set) = analysed(2);
    let t = set.tile_width() as i64;
    let (w, h) = (f.width, f.height);
    let mut g_max = 0.0f32;
    for y in 0..h {
        for x in 0..w {
            if x + 1 < w {
                g_max = g_max.max(f.distance2((x, y), (x + 1, y)));
            }
            if y + 1 < h {
                g_max = g_max.max(f.distance2((x, y), (x, y + 1)));
            }
        }
    }
    let e_max = set.report().max_seam_step_cost as f32;
    let bound = (g_max.sqrt() + 2.0 * e_max.sqrt()).powi(2);
    let gbar = set.report().neighbour_difference as f32;
    let (mut edge_sum, mut edge_n, mut inner_sum, mut inner_n) = (0.0f64, 0u64, 0.0f64, 0u64);
    let span = 8 * t;
    for y in -span / 2..span / 2 {
        for x in -span / 2..span / 2 {
            for q in [(x + 1, y), (x, y + 1)] {
                let across =
                    (x.div_euclid(t), y.div_euclid(t)) != (q.0.div_euclid(t), q.1.div_euclid(t));
                let jmp = jump(f, set, (x, y), q);
                if across {
                    assert!(
                        jmp <= bound * 1.0001,
                        "jump {jmp} at ({x},{y})→{q:?} exceeds {bound}"
                    );
                    edge_sum += jmp as f64;
                    edge_n += 1;
                } else {
                    inner_sum += jmp as f64;
                    inner_n += 1;
                }
            }
        }
    }
    let (edge_mean, inner_mean) = (edge_sum / edge_n as f64, inner_sum / inner_n as f64);
    assert!(
        edge_mean <= 1.5 * inner_mean,
        "tile edges {edge_mean} vs interior {inner_mean} (ḡ {gbar})"
    );

    // Control: the same tiling with each tile a plain crop at its source's origin.
    let origins = &set.report().source_origins;
    let crop = |x: i64, y: i64| -> (u32, u32) {
        let (i, j) = (x.div_euclid(t), y.div_euclid(t));
        let o = origins[set.corner_colour(i, j) as usize];
        (o[0] + x.rem_euclid(t) as u32, o[1] + y.rem_euclid(t) as u32)
    };
    let (mut crop_sum, mut crop_n) = (0.0f64, 0u64);
    for y in -span / 2..span / 2 {
        for x in (-span / 2..span / 2).filter(|x| (x + 1).rem_euclid(t) == 0) {
            crop_sum += common::d2(f, crop(x, y), crop(x + 1, y)) as f64;
            crop_n += 1;
        }
    }
    let crop_mean = crop_sum / crop_n as f64;
    assert!(
        crop_mean > 2.0 * edge_mean,
        "plain crops {crop_mean} vs roller {edge_mean}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// One map serves all slices: if slice B = α·A + β, the enlarged B is α·(enlarged A) + β.
    #[test]
    fn affine_slices_stay_affine(alpha in -3.0f32..3.0, beta in -2.0f32..2.0, seed in any::<u64>(), x0 in -5000i64..5000, y0 in -5000i64..5000) {
        let (f, set) = analysed(2);
        let set = with_seed(set, seed);
        let w = f.width;
        let a: Vec<[f32; 3]> = common::smooth_field(w, f.height, 3, seed ^ 1)
            .chunks(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect();
        let b: Vec<[f32; 3]> = a.iter().map(|t| t.map(|v| alpha * v + beta)).collect();
        let read = |s: &[[f32; 3]], x: u32, y: u32| s[y as usize * w + x as usize];
        let out_a = render_preview(&set, |x, y| read(&a, x, y), 64, 64);
        let out_b = render_preview(&set, |x, y| read(&b, x, y), 64, 64);
        for (pa, pb) in out_a.iter().zip(&out_b) {
            for c in 0..3 {
                prop_assert!((pb[c] - (alpha * pa[c] + beta)).abs() <= 1e-5 * (1.0 + pb[c].abs()));
            }
        }
        // Also away from the origin, through lookup directly.
        for k in 0..500i64 {
            let (x, y) = (x0 * 37 + k * 13, y0 * 41 - k * 7);
            let s = set.lookup(x, y);
            let (va, vb) = (read(&a, s.0, s.1), read(&b, s.0, s.1));
            prop_assert!((vb[0] - (alpha * va[0] + beta)).abs() <= 1e-5 * (1.0 + vb[0].abs()));
        }
    }
}

/// Over a 16×16-tile window every slice keeps its mean (±2 %) and spread (±5 %). The texture
/// is fine enough that every tile-sized region is representative; the Roller copies regions,
/// so it can only keep statistics that its source regions have.
#[test]
fn per_slice_mean_and_spread_are_preserved() {
    let (w, h) = (96, 96);
    let slices = common::fine_slices(w, h, 6, 77);
    let f = FeatureImage::from_slices(w, h, &slices, 6).unwrap();
    let set = analyze(&f, &AnalysisParams::default()).unwrap();
    let side = 16 * set.tile_width() as usize;
    let stats = |v: &[[f32; 3]]| -> [(f64, f64); 3] {
        let n = v.len() as f64;
        [0, 1, 2].map(|c| {
            let mean = v.iter().map(|t| t[c] as f64).sum::<f64>() / n;
            let var = v.iter().map(|t| (t[c] as f64 - mean).powi(2)).sum::<f64>() / n;
            (mean, var.sqrt())
        })
    };
    for (k, s) in slices.iter().enumerate() {
        let out = render_preview(&set, |x, y| s[y as usize * w + x as usize], side, side);
        let (a, b) = (stats(s), stats(&out));
        for c in 0..3 {
            let (m0, s0) = a[c];
            let (m1, s1) = b[c];
            assert!(
                (m1 - m0).abs() <= 0.02 * m0.abs(),
                "slice {k} ch {c}: mean {m1} vs {m0}"
            );
            assert!(
                (s1 - s0).abs() <= 0.05 * s0,
                "slice {k} ch {c}: std {s1} vs {s0}"
            );
        }
    }
}
