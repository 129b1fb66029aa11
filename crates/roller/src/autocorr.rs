//! Minimal tile size detection from the spatial frequency content: the autocorrelation of the
//! features along both axes gives the dominant period (woven and other regular materials) and
//! the correlation length (stochastic ones).

use rayon::prelude::*;

use crate::FeatureImage;

/// A local maximum of the autocorrelation counts as a period only above this value.
const PERIOD_THRESHOLD: f32 = 0.5;
/// ... and only if the autocorrelation dipped at least this much below it at a shorter lag.
const PERIOD_DIP: f32 = 0.1;
/// Stochastic textures: the tile must span this many correlation lengths.
const CORRELATION_SPANS: f32 = 4.0;

/// Normalised autocorrelation `A(t)` of the centred features along one axis for lags
/// `0..=max_lag`: `A(t) = mean_p ⟨G(p), G(p + t·e)⟩ / mean_p ‖G(p)‖²` over the texels where both
/// ends lie inside the sample (no wrap), G = F − mean(F). `A(0) = 1`; a constant image gives 0
/// at every other lag.
pub fn axis_autocorrelation(f: &FeatureImage, horizontal: bool, max_lag: usize) -> Vec<f32> {
    let (w, h, c) = (f.width, f.height, f.channels);
    let mut mean = vec![0.0f64; c];
    for t in f.data.chunks(c) {
        for (m, &v) in mean.iter_mut().zip(t) {
            *m += v as f64;
        }
    }
    let n = (w * h) as f64;
    let mean: Vec<f32> = mean.iter().map(|m| (m / n) as f32).collect();
    let g: Vec<f32> = f
        .data
        .chunks(c)
        .flat_map(|t| t.iter().zip(&mean).map(|(v, m)| v - m))
        .collect();
    let extent = if horizontal { w } else { h };
    let max_lag = max_lag.min(extent.saturating_sub(1));
    let sums: Vec<f64> = (0..=max_lag)
        .into_par_iter()
        .map(|t| {
            let mut s = 0.0f64;
            let mut count = 0usize;
            for y in 0..h {
                let (y2, x_end) = if horizontal {
                    (y, w - t)
                } else {
                    if y + t >= h {
                        break;
                    }
                    (y + t, w)
                };
                let mut row = 0.0f32;
                for x in 0..x_end {
                    let x2 = if horizontal { x + t } else { x };
                    let a = &g[(y * w + x) * c..(y * w + x + 1) * c];
                    let b = &g[(y2 * w + x2) * c..(y2 * w + x2 + 1) * c];
                    row += a.iter().zip(b).map(|(u, v)| u * v).sum::<f32>();
                }
                s += row as f64;
                count += x_end;
            }
            if count == 0 { 0.0 } else { s / count as f64 }
        })
        .collect();
    let var = sums[0];
    if var <= 0.0 {
        return (0..=max_lag)
            .map(|t| if t == 0 { 1.0 } else { 0.0 })
            .collect();
    }
    sums.iter().map(|s| (s / var) as f32).collect()
}

/// Period and correlation length read off one autocorrelation curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisStats {
    /// Smallest lag ≥ 2 at which `A` has a clear local maximum ≥ 0.5, if any.
    pub period: Option<usize>,
    /// Smallest lag at which `A` falls below 1/e (the curve's length if it never does).
    pub correlation_length: f32,
}

/// Reads period and correlation length from `a` (as returned by [`axis_autocorrelation`]).
///
/// The correlation length is measured above the curve's floor `max(0, min A)`: structure that
/// is constant along the axis (corduroy wales along y) keeps `A` on a high plateau at every lag,
/// which is no reason for a long tile, since such structure wraps at any length.
pub fn axis_stats(a: &[f32]) -> AxisStats {
    let floor = a
        .iter()
        .skip(1)
        .copied()
        .fold(f32::INFINITY, f32::min)
        .max(0.0);
    let floor = if floor.is_finite() { floor } else { 0.0 };
    let threshold = floor + (1.0 - floor) * (-1.0f32).exp();
    let correlation_length = a.iter().position(|&v| v < threshold).unwrap_or(a.len()) as f32;
    let mut period = None;
    let mut lowest = f32::INFINITY;
    for t in 1..a.len().saturating_sub(1) {
        lowest = lowest.min(a[t]);
        if t >= 2
            && a[t] >= PERIOD_THRESHOLD
            && a[t] >= a[t - 1]
            && a[t] >= a[t + 1]
            && lowest <= a[t] - PERIOD_DIP
        {
            period = Some(t);
            break;
        }
    }
    AxisStats {
        period,
        correlation_length,
    }
}

/// Greatest common divisor.
pub fn gcd(a: usize, b: usize) -> usize {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// Frequency analysis of a sample: what sizes the search should try.
#[derive(Clone, Debug, PartialEq)]
pub struct SizeAnalysis {
    /// Horizontal statistics.
    pub x: AxisStats,
    /// Vertical statistics.
    pub y: AxisStats,
    /// Tile sizes must be multiples of this when > 1 (the common period of both axes).
    pub step: usize,
    /// Smallest tile size worth trying (before the upper bound from the control field).
    pub min_size: usize,
}

/// The smallest tile length along an axis of `extent` texels that spans whole periods exactly.
/// In a sample that wraps seamlessly (`toroidal`) the true period divides the extent: a
/// detected integer period p near `extent / k` stands for that fraction, and only multiples of
/// `extent / gcd(extent, k)` are exact (corduroy: 64 / 3 = 21.3 texels, exact at 64 only).
pub fn exact_step(period: usize, extent: usize, toroidal: bool) -> usize {
    if !toroidal || period == 0 {
        return period;
    }
    let k = ((extent as f64 / period as f64).round() as usize).max(1);
    if (extent as f64 / k as f64 - period as f64).abs() < 1.0 {
        extent / gcd(extent, k)
    } else {
        period
    }
}

/// Period and correlation length along x and along y.
pub fn axis_statistics(f: &FeatureImage) -> (AxisStats, AxisStats) {
    // Lags up to three quarters of the sample, so a period of half the sample is still a
    // local maximum with a neighbour on either side.
    let ax = axis_autocorrelation(f, true, f.width * 3 / 4);
    let ay = axis_autocorrelation(f, false, f.height * 3 / 4);
    (axis_stats(&ax), axis_stats(&ay))
}

/// The size step and lower bound from the axis statistics of a `width × height` sample.
pub fn plan_sizes(
    x: AxisStats,
    y: AxisStats,
    width: usize,
    height: usize,
    toroidal: bool,
) -> SizeAnalysis {
    let px = x.period.map(|p| exact_step(p, width, toroidal));
    let py = y.period.map(|p| exact_step(p, height, toroidal));
    // Square tiles: a periodic tile must span whole periods in both directions.
    let step = match (px, py) {
        (Some(px), Some(py)) => px / gcd(px, py) * py,
        (Some(p), None) | (None, Some(p)) => p,
        (None, None) => 1,
    };
    let ell = x.correlation_length.max(y.correlation_length);
    let min_size = if step > 1 {
        step * ((CORRELATION_SPANS * ell / step as f32).ceil() as usize).max(1)
    } else {
        (CORRELATION_SPANS * ell).ceil() as usize
    };
    let min_size = min_size.max(crate::MIN_TILE_SIZE).div_ceil(step) * step;
    SizeAnalysis {
        x,
        y,
        step,
        min_size,
    }
}
