//! Procedural regular samples for the regularity tests and the `roll` previews: a motif of
//! large shapes and letters (a frame, a disc, a triangle, the letters "R", "T" and "L" drawn
//! with strokes) on a fine weave, repeated on a lattice, optionally with per-copy noise or
//! per-copy jitter.
#![allow(dead_code)]

use roller::FeatureImage;
use roller::hash::mix64;

/// Uniform value in [0, 1) per key.
pub fn hash01(seed: u64, k: u64) -> f32 {
    (mix64(seed ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15)) >> 40) as f32 / (1u64 << 24) as f32
}

/// The motif at (u, v) ∈ [0, 1)²: ink coverage of three colour "inks" (frame, shapes, letters).
pub fn motif(u: f32, v: f32) -> [f32; 3] {
    let mut ink = [0.0f32; 3];
    // Frame: a square outline.
    let edge = u.min(v).min(1.0 - u).min(1.0 - v);
    if (0.04..0.09).contains(&edge) {
        ink[0] = 1.0;
    }
    // A disc in the upper left and a triangle in the lower right.
    if (u - 0.3).powi(2) + (v - 0.3).powi(2) < 0.015 {
        ink[1] = 1.0;
    }
    if u > 0.55 && u < 0.85 && v > 0.55 && v < 0.85 && (u - 0.55) > (0.85 - v) {
        ink[1] = 0.7;
    }
    // Letters from strokes (x0, y0, x1, y1), in the upper right and lower left.
    let strokes: [[f32; 4]; 8] = [
        // "R" at (0.55..0.75, 0.15..0.45)
        [0.55, 0.15, 0.59, 0.45],
        [0.55, 0.15, 0.75, 0.19],
        [0.71, 0.15, 0.75, 0.30],
        [0.55, 0.27, 0.75, 0.31],
        // "T" at (0.15..0.40, 0.55..0.85)
        [0.15, 0.55, 0.40, 0.59],
        [0.26, 0.55, 0.30, 0.85],
        // "L"
        [0.42, 0.60, 0.46, 0.85],
        [0.42, 0.81, 0.52, 0.85],
    ];
    for s in strokes {
        if u >= s[0] && u < s[2] && v >= s[1] && v < s[3] {
            ink[2] = 1.0;
        }
    }
    // The R's leg: a diagonal stroke.
    if (0.62..0.76).contains(&u)
        && (0.30..0.45).contains(&v)
        && ((v - 0.30) - (u - 0.62)).abs() < 0.03
    {
        ink[2] = 1.0;
    }
    ink
}

/// A paper-like fine weave of period 6 × 8 texels.
pub fn weave(x: usize, y: usize) -> f32 {
    let a = ((x % 6) as f32 / 6.0 * std::f32::consts::TAU).sin();
    let b = ((y % 8) as f32 / 8.0 * std::f32::consts::TAU).sin();
    if (x / 6 + y / 8).is_multiple_of(2) {
        a
    } else {
        b
    }
}

/// A `size × size` sample of the motif repeated with period `period` (which should divide
/// `size`, and be a multiple of 24 so that the weave wraps), features of 3 channels. `noise`:
/// amplitude of texel noise that differs between motif copies (0 = exact copies).
pub fn motif_features(size: usize, period: usize, noise: f32, seed: u64) -> FeatureImage {
    let mut data = Vec::with_capacity(size * size * 3);
    for y in 0..size {
        for x in 0..size {
            let (u, v) = (
                (x % period) as f32 / period as f32,
                (y % period) as f32 / period as f32,
            );
            let ink = motif(u, v);
            let w = 0.25 * weave(x, y);
            let n = noise * (hash01(seed, (y * size + x) as u64) - 0.5);
            data.extend_from_slice(&[
                2.0 * ink[0] + w + n,
                2.0 * ink[1] - ink[0] + 0.5 * w + n,
                2.0 * ink[2] + 0.3 * w - n,
            ]);
        }
    }
    FeatureImage::new(size, size, 3, data).expect("finite features")
}

/// Discs and letters on a `cell`-texel lattice, each copy displaced by up to ±`jitter` texels
/// (per copy, at random) and with its own brightness: a near-regular sample, seamless on the
/// torus (`cell` must divide `size`).
pub fn jittered_features(size: usize, cell: usize, jitter: f32, seed: u64) -> FeatureImage {
    let cells = size / cell;
    let mut data = Vec::with_capacity(size * size * 3);
    for y in 0..size {
        for x in 0..size {
            let mut v = [0.0f32; 3];
            // The motif of the nearest cells (a displaced copy may reach into a neighbour).
            for cy in -1i64..=1 {
                for cx in -1i64..=1 {
                    let (i, j) = (
                        ((x / cell) as i64 + cx).rem_euclid(cells as i64),
                        ((y / cell) as i64 + cy).rem_euclid(cells as i64),
                    );
                    let k = (j as u64) * 1000 + i as u64;
                    let (ox, oy) = (
                        jitter * (2.0 * hash01(seed, 3 * k) - 1.0),
                        jitter * (2.0 * hash01(seed, 3 * k + 1) - 1.0),
                    );
                    let gain = 0.7 + 0.6 * hash01(seed, 3 * k + 2);
                    let base_x = ((x / cell) as i64 + cx) * cell as i64;
                    let base_y = ((y / cell) as i64 + cy) * cell as i64;
                    let u = (x as f32 - base_x as f32 - ox) / cell as f32;
                    let w = (y as f32 - base_y as f32 - oy) / cell as f32;
                    if (0.0..1.0).contains(&u) && (0.0..1.0).contains(&w) {
                        let ink = motif(u, w);
                        for c in 0..3 {
                            v[c] = v[c].max(gain * ink[c]);
                        }
                    }
                }
            }
            let n = 0.1 * (hash01(seed ^ 77, (y * size + x) as u64) - 0.5);
            data.extend_from_slice(&[2.0 * v[0] + n, 2.0 * v[1] + n, 2.0 * v[2] - n]);
        }
    }
    FeatureImage::new(size, size, 3, data).expect("finite features")
}

/// A seamless stationary stochastic sample: plane waves of whole cycles per sample
/// (wavelengths 5–16 texels for size 96) plus texel noise.
pub fn seamless_stochastic(size: usize, seed: u64) -> FeatureImage {
    let waves: Vec<[f32; 4]> = (0..18u64)
        .map(|k| {
            let kx = (6.0 + 14.0 * hash01(seed, 4 * k)).round()
                * if hash01(seed, 4 * k + 1) < 0.5 {
                    1.0
                } else {
                    -1.0
                };
            let ky = (hash01(seed, 4 * k + 2) * 20.0 - 10.0).round();
            [
                kx,
                ky,
                std::f32::consts::TAU * hash01(seed, 4 * k + 3),
                0.5 + hash01(seed, 999 + k),
            ]
        })
        .collect();
    let mut data = Vec::with_capacity(size * size * 3);
    for y in 0..size {
        for x in 0..size {
            for c in 0..3 {
                let mut v = 0.0;
                for wv in &waves[6 * c..6 * c + 6] {
                    let ph =
                        std::f32::consts::TAU * (wv[0] * x as f32 + wv[1] * y as f32) / size as f32;
                    v += wv[3] * (ph + wv[2]).sin();
                }
                v += 0.3 * hash01(seed ^ 0xabc, ((y * size + x) * 3 + c) as u64);
                data.push(v);
            }
        }
    }
    FeatureImage::new(size, size, 3, data).expect("finite features")
}

/// The motif on a brick lattice, a = (cell, 0), b = (cell / 2, cell): rows of motifs shifted
/// by half a motif, seamless on the torus when `size` is a multiple of 2·cell.
pub fn brick_features(size: usize, cell: usize) -> FeatureImage {
    let mut data = Vec::with_capacity(size * size * 3);
    for y in 0..size {
        for x in 0..size {
            let row = y / cell;
            let xs = (x + size - (row % 2) * (cell / 2)) % cell;
            let ink = motif(xs as f32 / cell as f32, (y % cell) as f32 / cell as f32);
            data.extend_from_slice(&[2.0 * ink[0], 2.0 * ink[1] - ink[0], 2.0 * ink[2]]);
        }
    }
    FeatureImage::new(size, size, 3, data).expect("finite features")
}
