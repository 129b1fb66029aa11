//! Small samples that tile seamlessly (like the bundled `btf-trace synth` corduroy and fabric,
//! 64² texels, exactly periodic with period 64 and shorter quasi-periods inside): the analysis
//! must read them on the torus, keep whole periods and give seamless enlargements.

use roller::{AnalysisParams, FeatureImage, analyze};

const N: usize = 64;
const TAU: f32 = std::f32::consts::TAU;

/// Deterministic value in [0, 1) per integer key.
fn hash01(seed: u64, k: u64) -> f32 {
    let mut z = seed ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
}

/// Smooth 64-periodic noise along one coordinate: cosine-interpolated values every 8 texels.
fn periodic_noise(seed: u64, line: u64, y: usize) -> f32 {
    let (k, f) = (y / 8, (y % 8) as f32 / 8.0);
    let a = hash01(seed, line * 64 + k as u64);
    let b = hash01(seed, line * 64 + ((k + 1) % (N / 8)) as u64);
    let s = 0.5 - 0.5 * (f * std::f32::consts::PI).cos();
    a + (b - a) * s
}

/// Corduroy-like: wales of period 16 along x (a ridge profile with steep flanks), each wale
/// varying randomly along y; periodic in x only, 64-periodic overall.
fn corduroy(seed: u64) -> FeatureImage {
    let mut data = Vec::with_capacity(N * N * 3);
    for y in 0..N {
        for x in 0..N {
            let phase = (x % 16) as f32 / 16.0;
            let ridge = (phase * TAU).sin().max(0.0).powf(0.5);
            let wale = (x / 16) as u64;
            let v = periodic_noise(seed, wale, y);
            data.extend_from_slice(&[
                3.0 * ridge + 0.8 * v * ridge,
                (phase * TAU).cos() + 0.5 * v,
                0.3 * periodic_noise(seed ^ 7, wale + 8, y),
            ]);
        }
    }
    FeatureImage::new(N, N, 3, data).expect("finite features")
}

/// Plain weave: 8-texel threads, over/under alternating (period 16 along both axes), each
/// thread with its own brightness.
fn weave(seed: u64) -> FeatureImage {
    let mut data = Vec::with_capacity(N * N * 3);
    for y in 0..N {
        for x in 0..N {
            let (warp, weft) = (x / 8, y / 8);
            let warp_on_top = (warp + weft) % 2 == 0;
            let (thread, across) = if warp_on_top {
                (hash01(seed, warp as u64), (x % 8) as f32 / 8.0)
            } else {
                (hash01(seed, 100 + weft as u64), (y % 8) as f32 / 8.0)
            };
            let bulge = (across * std::f32::consts::PI).sin();
            data.extend_from_slice(&[
                if warp_on_top { 2.0 } else { -2.0 } * bulge,
                bulge + 0.6 * thread,
                0.4 * thread * bulge,
            ]);
        }
    }
    FeatureImage::new(N, N, 3, data).expect("finite features")
}

/// Over a 5×5-tile window of the enlargement, `sample − enlarged` coordinate modulo `period`
/// along one axis is the same everywhere: the pattern never jumps phase at a tile edge.
fn phase_is_constant(tiles: &roller::TileSet, period: u32, horizontal: bool) -> bool {
    let span = 5 * tiles.tile_width().max(tiles.tile_height()) as i64;
    let phase = |x: i64, y: i64| {
        let (sx, sy) = tiles.lookup(x, y);
        let (s, e) = if horizontal {
            (sx as i64, x)
        } else {
            (sy as i64, y)
        };
        (s - e).rem_euclid(period as i64)
    };
    let p0 = phase(-7, -3);
    (-7..span).all(|y| (-7..span).all(|x| phase(x, y) == p0))
}

#[test]
fn corduroy_like_sample_wraps_with_whole_wales_and_no_phase_jumps() {
    for seed in [1u64, 2, 3] {
        let f = corduroy(seed);
        let tiles = analyze(&f, &AnalysisParams::default()).expect("analysis");
        let r = tiles.report();
        assert!(
            r.toroidal,
            "seed {seed}: the 64-periodic sample must be read on the torus"
        );
        assert_eq!(r.period[0], Some(16), "seed {seed}: {r:?}");
        assert_eq!(
            tiles.tile_width() % 16,
            0,
            "seed {seed}: tile {}",
            tiles.tile_width()
        );
        assert!(r.seam_cost < 0.2, "seed {seed}: q {}", r.seam_cost);
        assert!(
            r.corner_seam_cost < 0.5,
            "seed {seed}: cross {}",
            r.corner_seam_cost
        );
        assert!(
            phase_is_constant(&tiles, 16, true),
            "seed {seed}: wales jump sideways"
        );
        // Two sources that are not the same texels.
        let o = &r.source_origins;
        assert_eq!(o.len(), 2);
        assert_ne!(o[0], o[1]);
    }
}

#[test]
fn woven_sample_keeps_the_weave_phase_along_both_axes() {
    for seed in [4u64, 5] {
        let f = weave(seed);
        let tiles = analyze(&f, &AnalysisParams::default()).expect("analysis");
        let r = tiles.report();
        assert!(r.toroidal, "seed {seed}: {r:?}");
        assert_eq!(r.period, [Some(16), Some(16)], "seed {seed}");
        assert_eq!(tiles.tile_width() % 16, 0);
        assert!(r.seam_cost < 0.2, "seed {seed}: q {}", r.seam_cost);
        // The weave's lattice is the over/under checker: (8, 8) and (−8, 8), which holds the
        // 16-texel periods. Sources are aligned to it, so every texel's offset from texel
        // (−7, −3)'s differs from it by a lattice vector: the threads never shift.
        let in_lattice =
            |dx: i64, dy: i64| dx % 8 == 0 && dy % 8 == 0 && (dx / 8 - dy / 8) % 2 == 0;
        let offset = |x: i64, y: i64| {
            let (sx, sy) = tiles.lookup(x, y);
            (sx as i64 - x, sy as i64 - y)
        };
        let o0 = offset(-7, -3);
        let span = 5 * tiles.tile_width() as i64;
        for y in -7..span {
            for x in -7..span {
                let o = offset(x, y);
                assert!(
                    in_lattice(o.0 - o0.0, o.1 - o0.1),
                    "seed {seed}: threads shift at ({x}, {y}): {}",
                    r.synthesis
                );
            }
        }
    }
}

#[test]
fn a_sample_cut_mid_period_is_not_read_on_the_torus() {
    // Waves of period 12 do not fit 64 texels: the edge shifts them by a third of a period.
    let mut data = Vec::with_capacity(N * N * 2);
    for y in 0..N {
        for x in 0..N {
            let phase = (x % 12) as f32 / 12.0;
            data.extend_from_slice(&[3.0 * (phase * TAU).sin(), periodic_noise(9, 0, y)]);
        }
    }
    let f = FeatureImage::new(N, N, 2, data).expect("finite");
    let tiles = analyze(&f, &AnalysisParams::default()).expect("analysis");
    assert!(!tiles.report().toroidal);
}
