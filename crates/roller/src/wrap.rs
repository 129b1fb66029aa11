//! Samples that tile seamlessly: reading them on the torus.
//!
//! A periodic sample whose size is a whole number of periods (a synthetic weave, a sample
//! cropped to its repeat) continues across its own edges as naturally as anywhere inside. Such
//! a sample can be read with wrap-around: a source region may then start anywhere and reach
//! across the edge, so the tile size is no longer limited by packing disjoint regions into the
//! sample, and tiles can span the whole sample (the only exact multiple of a period such as
//! 64 / 3 texels). The analysis runs on a wrapped copy of the features ([`wrapped`]) and
//! reduces the coordinates modulo the sample size at the end.

use crate::FeatureImage;

/// The wrap step must cost at most this many times the 90th percentile of the sample's own
/// column (row) steps along the same axis.
const SEAMLESS_FACTOR: f64 = 1.5;

/// Mean feature step across each of the `n` lines `0..n` of one axis, the last one being the
/// wrap step from line n − 1 to line 0.
fn line_steps(f: &FeatureImage, horizontal: bool) -> Vec<f64> {
    let (w, h) = (f.width, f.height);
    let (n, along) = if horizontal { (w, h) } else { (h, w) };
    (0..n)
        .map(|k| {
            let next = (k + 1) % n;
            let s: f64 = (0..along)
                .map(|a| {
                    let (p, q) = if horizontal {
                        ((k, a), (next, a))
                    } else {
                        ((a, k), (a, next))
                    };
                    f.distance2(p, q) as f64
                })
                .sum();
            s / along.max(1) as f64
        })
        .collect()
}

/// Whether the sample's opposite edges match along one axis: the mean step from its last
/// column (row) to its first is no larger than the steps it takes between its own columns
/// (rows), up to [`SEAMLESS_FACTOR`] times their 90th percentile. The comparison is with the
/// same axis because anisotropic samples (ridges) step very differently along x and y.
pub fn axis_is_seamless(f: &FeatureImage, horizontal: bool) -> bool {
    let steps = line_steps(f, horizontal);
    if steps.len() < 4 {
        return false;
    }
    let (wrap, inner) = steps.split_last().expect("at least 4 lines");
    let mut inner = inner.to_vec();
    inner.sort_by(f64::total_cmp);
    let p90 = inner[(inner.len() * 9 / 10).min(inner.len() - 1)];
    *wrap <= SEAMLESS_FACTOR * p90
}

/// Whether a sample with period `p` along one axis keeps that period across its own edge:
/// pairs one period apart that wrap around (`(x + p) mod n` with x + p ≥ n) match closer to
/// the in-phase pairs one period apart inside the sample than to out-of-phase pairs half a
/// period apart. A sample whose size is not a whole number of periods puts the wrapped pairs
/// out of phase; per-thread variation affects wrapped and inside pairs alike. Steep periodic
/// structure (corduroy ridge flanks) makes the plain step test of [`axis_is_seamless`]
/// unreliable; this one is not.
pub fn period_wraps(f: &FeatureImage, horizontal: bool, p: usize) -> bool {
    let (w, h) = (f.width, f.height);
    let (n, along) = if horizontal { (w, h) } else { (h, w) };
    if p == 0 || p >= n {
        return false;
    }
    let half = (p / 2).max(1);
    let (mut inside, mut wrapped, mut ni, mut nw) = (0.0f64, 0.0f64, 0usize, 0usize);
    let (mut off, mut no) = (0.0f64, 0usize);
    for k in 0..n {
        let j = (k + p) % n;
        for a in 0..along {
            let (u, v) = if horizontal {
                ((k, a), (j, a))
            } else {
                ((a, k), (a, j))
            };
            let d = f.distance2(u, v) as f64;
            if k + half < n {
                let (u2, v2) = if horizontal {
                    ((k, a), (k + half, a))
                } else {
                    ((a, k), (a, k + half))
                };
                off += f.distance2(u2, v2) as f64;
                no += 1;
            }
            if k + p < n {
                inside += d;
                ni += 1;
            } else {
                wrapped += d;
                nw += 1;
            }
        }
    }
    let inside = inside / ni.max(1) as f64;
    let wrapped = wrapped / nw.max(1) as f64;
    let off = off / no.max(1) as f64;
    wrapped <= inside + 0.5 * (off - inside).max(0.0) + 1e-9 * (1.0 + inside)
}

/// Whether the sample tiles seamlessly along both axes, so that it may be read toroidally.
/// `periods` are the detected periods along x and y ([`crate::autocorr::axis_statistics`]):
/// along a periodic axis the period must carry over the edge ([`period_wraps`]), along
/// another the wrap step must look like the sample's own steps ([`axis_is_seamless`]).
pub fn is_seamless(f: &FeatureImage, periods: [Option<usize>; 2]) -> bool {
    let axis = |horizontal: bool, p: Option<usize>| match p {
        Some(p) => period_wraps(f, horizontal, p),
        None => axis_is_seamless(f, horizontal),
    };
    axis(true, periods[0]) && axis(false, periods[1])
}

/// The features repeated periodically over `(w + pad_x) × (h + pad_y)` texels: texel (x, y) is
/// the sample's (x mod w, y mod h). Regions starting inside the sample and at most `w + pad_x`
/// texels wide fit.
pub fn wrapped(f: &FeatureImage, pad_x: usize, pad_y: usize) -> FeatureImage {
    let (w, h, c) = (f.width, f.height, f.channels);
    let (ew, eh) = (w + pad_x, h + pad_y);
    let mut data = Vec::with_capacity(ew * eh * c);
    for y in 0..eh {
        for x in 0..ew {
            data.extend_from_slice(f.texel(x % w, y % h));
        }
    }
    FeatureImage {
        width: ew,
        height: eh,
        channels: c,
        data,
    }
}

/// Toroidal Chebyshev distance between two origins in a `w × h` sample.
pub fn torus_distance(a: (usize, usize), b: (usize, usize), w: usize, h: usize) -> usize {
    let dx = (a.0 % w).abs_diff(b.0 % w);
    let dy = (a.1 % h).abs_diff(b.1 % h);
    dx.min(w - dx).max(dy.min(h - dy))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(w: usize, h: usize, f: impl Fn(usize, usize) -> f32) -> FeatureImage {
        let data = (0..w * h).map(|p| f(p % w, p / w)).collect();
        FeatureImage::new(w, h, 1, data).unwrap()
    }

    #[test]
    fn periodic_sample_is_seamless_and_a_ramp_is_not() {
        let tau = std::f32::consts::TAU;
        let periodic = image(48, 40, |x, y| {
            (tau * x as f32 / 16.0).sin() + 0.5 * (tau * y as f32 / 20.0).cos()
        });
        assert!(is_seamless(&periodic, [None, None]));
        assert!(is_seamless(&periodic, [Some(16), Some(20)]));
        // The same waves at periods that do not divide the sample break at its edges.
        let cut = image(48, 40, |x, y| {
            (tau * x as f32 / 13.0).sin() + 0.5 * (tau * y as f32 / 17.0).cos()
        });
        assert!(!is_seamless(&cut, [None, None]));
        assert!(!is_seamless(&cut, [Some(13), Some(17)]));
        let ramp = image(32, 32, |x, y| (x + y) as f32);
        assert!(!axis_is_seamless(&ramp, true) && !axis_is_seamless(&ramp, false));
    }

    #[test]
    fn wrapped_repeats_and_distance_wraps() {
        let f = image(5, 3, |x, y| (x * 10 + y) as f32);
        let e = wrapped(&f, 7, 4);
        assert_eq!((e.width, e.height), (12, 7));
        for y in 0..7 {
            for x in 0..12 {
                assert_eq!(e.texel(x, y), f.texel(x % 5, y % 3));
            }
        }
        assert_eq!(torus_distance((0, 0), (4, 2), 5, 3), 1);
        assert_eq!(torus_distance((1, 1), (3, 1), 5, 3), 2);
        assert_eq!(torus_distance((2, 0), (7, 3), 5, 3), 0);
    }
}
