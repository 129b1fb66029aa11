//! The multi-channel feature image the analysis works on, and the feature builder
//! (log compression of a spread subset of BTF slices, then PCA).
//!
//! `roller` never sees BTF files: the caller decodes a subset of slices (through `btf`) and hands
//! them to [`FeatureImage::from_slices`]. Because the PCA basis is orthonormal, squared distances
//! between feature vectors equal squared distances between the (log-compressed, centred) stacked
//! slice vectors, up to the discarded residual: one seam chosen on the features serves all slices.

use rayon::prelude::*;

use crate::RollerError;

/// A row-major `width × height` image with `channels` values per texel:
/// `data[(y * width + x) * channels + c]`.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Values per texel.
    pub channels: usize,
    /// `width · height · channels` finite values.
    pub data: Vec<f32>,
}

/// Largest feature magnitude accepted (its square summed over channels stays finite in f32).
const MAX_FEATURE: f32 = 1e15;

/// At most this many texels feed the covariance; the projection uses every texel.
const MAX_COVARIANCE_SAMPLES: usize = 16_384;

impl FeatureImage {
    /// Wraps `data` after checking its length and that every value is finite.
    pub fn new(
        width: usize,
        height: usize,
        channels: usize,
        data: Vec<f32>,
    ) -> Result<Self, RollerError> {
        let f = FeatureImage {
            width,
            height,
            channels,
            data,
        };
        f.validate()?;
        Ok(f)
    }

    /// Checks the invariants; `analyze` calls it because the fields are public.
    pub fn validate(&self) -> Result<(), RollerError> {
        if self.width == 0 || self.height == 0 || self.channels == 0 {
            return Err(RollerError::InvalidFeatures(format!(
                "feature image is {}×{} with {} channels; every dimension must be at least 1",
                self.width, self.height, self.channels
            )));
        }
        if self.width > 65_535 || self.height > 65_535 {
            return Err(RollerError::InvalidFeatures(format!(
                "sample of {}×{} texels is larger than the 65535×65535 a tile map can address",
                self.width, self.height
            )));
        }
        let expected = self.width * self.height * self.channels;
        if self.data.len() != expected {
            return Err(RollerError::InvalidFeatures(format!(
                "feature image holds {} values, but {}×{}×{} needs {expected}",
                self.data.len(),
                self.width,
                self.height,
                self.channels
            )));
        }
        // Squared distances of larger values could overflow f32.
        if let Some(i) = self
            .data
            .iter()
            .position(|v| !v.is_finite() || v.abs() > MAX_FEATURE)
        {
            let texel = i / self.channels;
            return Err(RollerError::InvalidFeatures(format!(
                "feature value at texel ({}, {}) channel {} is not finite or exceeds 1e15 in magnitude; \
                 normalise the features",
                texel % self.width,
                texel / self.width,
                i % self.channels
            )));
        }
        Ok(())
    }

    /// The feature vector of texel (x, y).
    #[inline]
    pub fn texel(&self, x: usize, y: usize) -> &[f32] {
        let i = (y * self.width + x) * self.channels;
        &self.data[i..i + self.channels]
    }

    /// Squared Euclidean distance between the features of texels `a` and `b`, given as (x, y).
    #[inline]
    pub fn distance2(&self, a: (usize, usize), b: (usize, usize)) -> f32 {
        let (p, q) = (self.texel(a.0, a.1), self.texel(b.0, b.1));
        p.iter().zip(q).map(|(u, v)| (u - v) * (u - v)).sum()
    }

    /// The natural neighbour difference ḡ: mean squared feature distance between 4-neighbours
    /// (no wrap). All seam costs are normalised by it.
    pub fn neighbour_difference(&self) -> f32 {
        let (w, h) = (self.width, self.height);
        let rows: Vec<(f64, usize)> = (0..h)
            .into_par_iter()
            .map(|y| {
                let mut s = 0.0f64;
                let mut n = 0usize;
                for x in 0..w {
                    if x + 1 < w {
                        s += self.distance2((x, y), (x + 1, y)) as f64;
                        n += 1;
                    }
                    if y + 1 < h {
                        s += self.distance2((x, y), (x, y + 1)) as f64;
                        n += 1;
                    }
                }
                (s, n)
            })
            .collect();
        let (s, n) = rows.iter().fold((0.0, 0), |(a, b), (c, d)| (a + c, b + d));
        if n == 0 { 0.0 } else { (s / n as f64) as f32 }
    }

    /// Builds `components` PCA features from BTF slices.
    ///
    /// Each slice is `width · height` linear RGB texels (row-major). Per slice, values are
    /// compressed as `ln(1 + v / mean)` (mean over the slice, so dark and bright slices weigh
    /// alike and highlights do not dominate the squared error; negative values count as 0).
    /// Texel vectors of D = 3·slices values are centred and projected onto the `components`
    /// dominant eigenvectors of their D×D covariance (estimated from at most 16384 texels
    /// picked by a fixed hash, so periodic content cannot alias). `components` is clamped to D.
    pub fn from_slices<S>(
        width: usize,
        height: usize,
        slices: &[S],
        components: usize,
    ) -> Result<FeatureImage, RollerError>
    where
        S: AsRef<[[f32; 3]]> + Sync,
    {
        if slices.is_empty() {
            return Err(RollerError::InvalidFeatures(
                "no slices given to build features from; pass at least one".into(),
            ));
        }
        if components == 0 {
            return Err(RollerError::InvalidFeatures(
                "0 feature components requested; ask for at least 1".into(),
            ));
        }
        let texels = width * height;
        if texels == 0 {
            return Err(RollerError::InvalidFeatures(format!(
                "slices of {width}×{height} texels are empty"
            )));
        }
        for (k, s) in slices.iter().enumerate() {
            let s = s.as_ref();
            if s.len() != texels {
                return Err(RollerError::InvalidFeatures(format!(
                    "slice {k} has {} texels, expected {width}×{height} = {texels}",
                    s.len()
                )));
            }
            if let Some(i) = s.iter().position(|t| t.iter().any(|v| !v.is_finite())) {
                return Err(RollerError::InvalidFeatures(format!(
                    "slice {k} has a non-finite value at texel ({}, {})",
                    i % width,
                    i / width
                )));
            }
        }
        let d = 3 * slices.len();
        let components = components.min(d);
        // Reference level per slice: its mean, so ln(1 + v/ref) is scale-free per slice.
        let inv_ref: Vec<f32> = slices
            .par_iter()
            .map(|s| {
                let sum: f64 = s
                    .as_ref()
                    .iter()
                    .map(|t| t.iter().map(|&v| v.max(0.0) as f64).sum::<f64>())
                    .sum();
                let mean = sum / (3 * texels) as f64;
                if mean > 1e-30 {
                    (1.0 / mean) as f32
                } else {
                    1.0
                }
            })
            .collect();
        let transformed = |p: usize, out: &mut [f32]| {
            for (k, s) in slices.iter().enumerate() {
                let t = s.as_ref()[p];
                for c in 0..3 {
                    out[3 * k + c] = (t[c].max(0.0) * inv_ref[k]).ln_1p();
                }
            }
        };

        // Covariance sample: distinct texels by a fixed hash (or all of them when few).
        let samples: Vec<usize> = if texels <= MAX_COVARIANCE_SAMPLES {
            (0..texels).collect()
        } else {
            let mut picked: Vec<usize> = (0..texels)
                .filter(|&p| {
                    let h = crate::hash::mix64(p as u64 ^ 0x5bd1_e995);
                    (h % texels as u64) < MAX_COVARIANCE_SAMPLES as u64
                })
                .collect();
            picked.truncate(MAX_COVARIANCE_SAMPLES);
            picked
        };
        let ns = samples.len();
        // x[dim][sample], so that covariance entries are contiguous dot products.
        let mut rows = vec![0.0f32; ns * d];
        rows.par_chunks_mut(d)
            .zip(samples.par_iter())
            .for_each(|(out, &p)| transformed(p, out));
        let mut mean = vec![0.0f64; d];
        for r in rows.chunks(d) {
            for (m, &v) in mean.iter_mut().zip(r) {
                *m += v as f64;
            }
        }
        for m in &mut mean {
            *m /= ns as f64;
        }
        let mut cols = vec![0.0f32; d * ns];
        for (s, r) in rows.chunks(d).enumerate() {
            for (dim, &v) in r.iter().enumerate() {
                cols[dim * ns + s] = v - mean[dim] as f32;
            }
        }
        drop(rows);
        // Blocked over samples so that one block of every dimension stays in cache while all
        // pairs use it; each row of the upper triangle is owned by one task.
        const BLOCK: usize = 512;
        let cov_rows: Vec<Vec<f64>> = (0..d)
            .into_par_iter()
            .map(|i| {
                let mut row = vec![0.0f64; d];
                for start in (0..ns).step_by(BLOCK) {
                    let end = (start + BLOCK).min(ns);
                    let a = &cols[i * ns + start..i * ns + end];
                    for j in i..d {
                        row[j] += dot_f32(a, &cols[j * ns + start..j * ns + end]);
                    }
                }
                for v in &mut row {
                    *v /= ns as f64;
                }
                row
            })
            .collect();
        let mut cov = vec![0.0f64; d * d];
        for i in 0..d {
            for j in i..d {
                cov[i * d + j] = cov_rows[i][j];
                cov[j * d + i] = cov_rows[i][j];
            }
        }
        let (_values, vectors) = crate::eigen::top_eigen(&cov, d, components);
        let basis: Vec<f32> = vectors
            .iter()
            .flat_map(|v| v.iter().map(|&x| x as f32))
            .collect();
        let mean32: Vec<f32> = mean.iter().map(|&m| m as f32).collect();
        // Per row: the centred, compressed values as a D × width block (one slice row after
        // another, streaming each slice), then every component as a sum of scaled block rows,
        // which vectorises along the row.
        let mut data = vec![0.0f32; texels * components];
        data.par_chunks_mut(width * components)
            .enumerate()
            .for_each(|(y, out_row)| {
                let mut block = vec![0.0f32; d * width];
                for (k, slice) in slices.iter().enumerate() {
                    let row = &slice.as_ref()[y * width..(y + 1) * width];
                    for c in 0..3 {
                        let dim = 3 * k + c;
                        let dst = &mut block[dim * width..(dim + 1) * width];
                        for (o, t) in dst.iter_mut().zip(row) {
                            *o = (t[c].max(0.0) * inv_ref[k]).ln_1p() - mean32[dim];
                        }
                    }
                }
                let mut acc = vec![0.0f32; width];
                for c in 0..components {
                    acc.fill(0.0);
                    let u = &basis[c * d..(c + 1) * d];
                    for (dim, &ud) in u.iter().enumerate() {
                        let src = &block[dim * width..(dim + 1) * width];
                        for (a, &b) in acc.iter_mut().zip(src) {
                            *a += ud * b;
                        }
                    }
                    for (x, &a) in acc.iter().enumerate() {
                        out_row[x * components + c] = a;
                    }
                }
            });
        FeatureImage::new(width, height, components, data)
    }
}

/// f32 dot product with eight independent accumulators (vectorises well) summed in f64.
fn dot_f32(a: &[f32], b: &[f32]) -> f64 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ra
        .iter()
        .zip(rb)
        .map(|(x, y)| (*x as f64) * (*y as f64))
        .sum();
    acc.iter().map(|&v| v as f64).sum::<f64>() + tail
}
