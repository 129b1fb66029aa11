//! How much the enlarged texture repeats: its normalised correlation at the sample period.
//!
//! `R(d) = Σ_p ⟨G(p), G(p + d)⟩ / √(Σ_p ‖G(p)‖² · Σ_p ‖G(p + d)‖²)` over a window of the
//! enlarged features, G(p) = F(lookup(p)) − mean F, for d = (W, 0) and (0, H) (the sample size);
//! the measure is the mean of the two. Plain repetition of the sample gives exactly 1; a
//! stochastic enlargement that no longer repeats at the sample period gives much less.

use rayon::prelude::*;

use crate::{FeatureImage, TileSet};

/// Side of the window, in sample sizes, over which [`repetition`] correlates.
const WINDOW_SAMPLES: usize = 2;
/// ... but at most this many texels on a side (the measure is a mean; more adds nothing).
const MAX_WINDOW: usize = 768;

/// Normalised correlation of the enlarged features at shift (dx, dy) over the window
/// `0..n_x × 0..n_y` of the enlarged texture.
pub fn correlation_at(
    tiles: &TileSet,
    f: &FeatureImage,
    d: (i64, i64),
    window: (usize, usize),
) -> f64 {
    let c = f.channels;
    let mut mean = vec![0.0f64; c];
    for t in f.data.chunks(c) {
        for (m, &v) in mean.iter_mut().zip(t) {
            *m += v as f64;
        }
    }
    let n = (f.width * f.height) as f64;
    let mean: Vec<f32> = mean.iter().map(|m| (m / n) as f32).collect();
    let (s_ab, s_aa, s_bb) = (0..window.1 as i64)
        .into_par_iter()
        .map(|y| {
            let (mut ab, mut aa, mut bb) = (0.0f64, 0.0f64, 0.0f64);
            for x in 0..window.0 as i64 {
                let p = tiles.lookup(x, y);
                let q = tiles.lookup(x + d.0, y + d.1);
                let (u, v) = (
                    f.texel(p.0 as usize, p.1 as usize),
                    f.texel(q.0 as usize, q.1 as usize),
                );
                let (mut r_ab, mut r_aa, mut r_bb) = (0.0f32, 0.0f32, 0.0f32);
                for k in 0..c {
                    let (g, h) = (u[k] - mean[k], v[k] - mean[k]);
                    r_ab += g * h;
                    r_aa += g * g;
                    r_bb += h * h;
                }
                ab += r_ab as f64;
                aa += r_aa as f64;
                bb += r_bb as f64;
            }
            (ab, aa, bb)
        })
        .reduce(|| (0.0, 0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2));
    let norm = (s_aa * s_bb).sqrt();
    if norm > 0.0 { s_ab / norm } else { 1.0 }
}

/// The repetition measure of `tiles` over the features `f` of its sample: the mean normalised
/// correlation at shifts (W, 0) and (0, H). 1 = plain repetition.
pub fn repetition(tiles: &TileSet, f: &FeatureImage) -> f64 {
    let (w, h) = (f.width, f.height);
    let window = (
        (WINDOW_SAMPLES * w).min(MAX_WINDOW).max(w),
        (WINDOW_SAMPLES * h).min(MAX_WINDOW).max(h),
    );
    0.5 * (correlation_at(tiles, f, (w as i64, 0), window)
        + correlation_at(tiles, f, (0, h as i64), window))
}
