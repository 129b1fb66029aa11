//! Evaluation straight from a factored BTF (DESIGN.md §5, issue 11): per colour channel the
//! (light·view) × texel matrix is `A · Sᵀ` with K components, an angular factor row per
//! (light, view) pair and a spatial factor row per texel. Nothing is ever expanded to slices.
//!
//! Layout for the hot loop: every factor row holds the three channels' K values back to back,
//! each padded with zeros to a multiple of 8 (`kp`), f32, and starts on a 64-byte cache line; a
//! channel whose factor is shared by all channels (FMF's spatial or angular side) is stored once
//! and read at offset 0. Linear colour models blend first — the angular rows by the up to 9
//! direction weights, the spatial rows by the 4 bilinear weights — and then take one K-long dot
//! product per channel; logarithmic models decode every (pair, tap) product and blend the
//! decoded values, as a raw dataset blends its decoded slices.
//!
//! The kernels are chosen once per dataset at run time ([`kernel`]): AVX2 + FMA where the CPU
//! has them (the build targets baseline x86-64), the portable loops elsewhere.

mod features;
mod kernel;
#[cfg(test)]
mod tests;

use crate::directions::{Weights3, combine};
use crate::ubo2014::color::ColorModel;
use glam::Vec3;
pub(crate) use kernel::Kernels;

/// Components are padded to a multiple of this (one AVX register of f32).
pub(crate) const LANES: usize = 8;
/// Floats per cache line: rows start on one.
const LINE: usize = 16;

/// One cache line of factor values; the storage unit of a [`Side`], so rows are line-aligned.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
struct Line([f32; LINE]);

/// One side (angular or spatial) of a factorisation in the hot-loop layout.
#[derive(Debug, Clone)]
pub(crate) struct Side {
    /// Row-major, `stride` floats per row.
    lines: Vec<Line>,
    /// Rows held.
    rows: usize,
    /// Floats per row: 3·kp, or kp when all channels share the side, rounded up to a line.
    pub stride: usize,
    /// Where channel c's kp values start in a row.
    pub offset: [usize; 3],
    /// Whether all channels share this side (stored once).
    pub shared: bool,
}

impl Side {
    /// An empty side of `rows` rows, per channel or shared.
    pub fn zeros(rows: usize, kp: usize, shared: bool) -> Side {
        let used = if shared { kp } else { 3 * kp };
        let stride = used.div_ceil(LINE) * LINE;
        Side {
            lines: vec![Line::default(); rows * stride / LINE],
            rows,
            stride,
            offset: if shared { [0; 3] } else { [0, kp, 2 * kp] },
            shared,
        }
    }

    /// All values, row-major.
    #[inline(always)]
    pub fn data(&self) -> &[f32] {
        // SAFETY: `Line` is `repr(C)` over `[f32; LINE]`, so the lines are LINE·len contiguous f32.
        unsafe { std::slice::from_raw_parts(self.lines.as_ptr().cast(), self.lines.len() * LINE) }
    }

    /// All values, row-major, for filling.
    pub fn data_mut(&mut self) -> &mut [f32] {
        // SAFETY: as in `data`, with the unique borrow of the lines.
        unsafe {
            std::slice::from_raw_parts_mut(self.lines.as_mut_ptr().cast(), self.lines.len() * LINE)
        }
    }

    /// Rows held.
    #[inline(always)]
    pub fn rows(&self) -> usize {
        self.rows
    }

    #[inline(always)]
    fn row(&self, r: usize) -> &[f32] {
        &self.data()[r * self.stride..(r + 1) * self.stride]
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.lines.len() * LINE * 4
    }
}

/// A factored BTF ready to evaluate.
#[derive(Debug, Clone)]
pub struct Factors {
    /// Components per channel as stored.
    pub(crate) k: [usize; 3],
    /// Padded component count.
    pub(crate) kp: usize,
    /// One row per (light, view): row l + nL·v.
    pub(crate) angular: Side,
    /// One row per texel: row x + W·y, y = 0 the first stored (top) image row.
    pub(crate) spatial: Side,
    pub(crate) model: ColorModel,
    /// cos θ_l per light when the data lack it (cosine flag 0): B = value · cos θ_l.
    pub(crate) cos_light: Option<Vec<f32>>,
    pub(crate) lights: usize,
    pub(crate) width: u32,
    pub(crate) height: u32,
    /// The evaluation kernels for this layout and CPU ([`Kernels::select`]).
    pub(crate) kernels: Kernels,
}

impl Factors {
    /// Components per channel.
    pub fn components(&self) -> [usize; 3] {
        self.k
    }

    /// The colour model.
    pub fn color_model(&self) -> ColorModel {
        self.model
    }

    /// Bytes of the resident factors.
    pub fn bytes(&self) -> usize {
        self.angular.bytes()
            + self.spatial.bytes()
            + self.cos_light.as_ref().map_or(0, |c| c.len() * 4)
    }

    /// The name of the evaluation kernel in use (`"avx2+fma"`, `"portable"`), for `info` and
    /// benchmarks.
    pub fn kernel_name(&self) -> &'static str {
        self.kernels.name
    }

    #[inline(always)]
    fn pair_weight(&self, l: u32, w: f32) -> f32 {
        match &self.cos_light {
            Some(c) => w * c[l as usize],
            None => w,
        }
    }

    /// The angular row of (l, v), checked: the kernels read rows without bounds checks.
    #[inline(always)]
    fn angular_row(&self, l: u32, v: u32) -> usize {
        let r = l as usize + self.lights * v as usize;
        assert!(
            (l as usize) < self.lights && r < self.angular.rows(),
            "factored BTF: pair ({l}, {v}) out of range"
        );
        r
    }

    #[inline(always)]
    fn spatial_row(&self, x: u32, y: u32) -> usize {
        let x = if x < self.width { x } else { x % self.width };
        let y = if y < self.height { y } else { y % self.height };
        x as usize + self.width as usize * y as usize
    }

    /// Σ_pairs Σ_taps w_pair · b_tap · B(pair, tap): the BTF at four source texels (bilinear or
    /// any taps the caller chose, e.g. through a tile map) for weighted (light, view) pairs
    /// (at most 9 are read). Coordinates wrap. Pair indices must be in range (the interpolators
    /// give only such); one out of range panics.
    #[inline]
    pub fn eval(&self, pairs: &[(u32, u32, f32)], texels: &[(u32, u32); 4], b: &[f32; 4]) -> Vec3 {
        let pairs = &pairs[..pairs.len().min(9)];
        if self.model.is_linear() {
            let (c, wsum) = (self.kernels.linear)(self, pairs, texels, b);
            self.finish_linear(c, wsum, b)
        } else {
            (self.kernels.decoded)(self, pairs, texels, b)
        }
    }

    /// [`Factors::eval`] for the (light, view) pairs [`crate::directions::combine`] makes of
    /// `lights` × `views`, without making them: the same value to the bit (the same pairs, in
    /// the same order, through the same kernel), for callers that hold the two weight sets.
    #[inline]
    pub fn eval_weights(
        &self,
        lights: &Weights3,
        views: &Weights3,
        texels: &[(u32, u32); 4],
        b: &[f32; 4],
    ) -> Vec3 {
        if self.model.is_linear() {
            let (c, wsum) = (self.kernels.linear_weights)(self, lights, views, texels, b);
            self.finish_linear(c, wsum, b)
        } else {
            let (pairs, n) = combine(lights, views);
            (self.kernels.decoded)(self, &pairs[..n], texels, b)
        }
    }

    /// [`Factors::eval`] through the portable kernels whatever the CPU: the baseline the
    /// benchmark compares the dispatched kernels with.
    pub fn eval_portable(
        &self,
        pairs: &[(u32, u32, f32)],
        texels: &[(u32, u32); 4],
        b: &[f32; 4],
    ) -> Vec3 {
        let pairs = &pairs[..pairs.len().min(9)];
        if self.model.is_linear() {
            let (c, wsum) = kernel::portable::linear(self, pairs, texels, b);
            self.finish_linear(c, wsum, b)
        } else {
            kernel::portable::decoded(self, pairs, texels, b)
        }
    }

    /// RGB of blended linear channels `c`, whose pair weights sum to `wsum`.
    #[inline(always)]
    fn finish_linear(&self, c: [f32; 3], wsum: f32, b: &[f32; 4]) -> Vec3 {
        let l = self.model.linear(c);
        let o = self.model.offset();
        let wsum = wsum * (b[0] + b[1] + b[2] + b[3]);
        Vec3::new(l[0] + o[0] * wsum, l[1] + o[1] * wsum, l[2] + o[2] * wsum)
    }

    /// The decoded value of angular row `ar` at spatial row `sr` (before the cosine).
    #[inline]
    fn texel_rows(&self, ar: usize, sr: usize) -> [f32; 3] {
        let (a, s, kp) = (self.angular.row(ar), self.spatial.row(sr), self.kp);
        let mut c = [0f32; 3];
        for (ch, out) in c.iter_mut().enumerate() {
            let ao = self.angular.offset[ch];
            let so = self.spatial.offset[ch];
            *out = dot(&a[ao..ao + kp], &s[so..so + kp]);
        }
        self.model.decode(c)
    }

    /// B at measured pair (light, view) and texel (x, y): the file's own decode (colour model,
    /// logarithm, cosine rule).
    pub fn texel(&self, light: u32, view: u32, x: u32, y: u32) -> [f32; 3] {
        let v = self.texel_rows(self.angular_row(light, view), self.spatial_row(x, y));
        let w = self.pair_weight(light, 1.0);
        v.map(|c| c * w)
    }

    /// Slice (light, view) expanded: width × height RGB, row 0 first.
    pub fn slice(&self, light: u32, view: u32) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.width as usize * self.height as usize * 3);
        for y in 0..self.height {
            for x in 0..self.width {
                out.extend(self.texel(light, view, x, y));
            }
        }
        out
    }

    /// Mean B of every slice (index light · views + view, as the tracer's tables want): exact
    /// for linear models (the angular rows against the mean spatial row); for logarithmic models
    /// the mean over a grid of at most 32 × 32 texels.
    pub fn mean_table(&self, views: usize) -> Vec<Vec3> {
        let n = self.width as usize * self.height as usize;
        let mut table = vec![Vec3::ZERO; self.lights * views];
        if self.model.is_linear() {
            let mut mean = vec![0f64; self.spatial.stride];
            for r in 0..n {
                for (m, &v) in mean.iter_mut().zip(self.spatial.row(r)) {
                    *m += v as f64;
                }
            }
            let mean: Vec<f32> = mean.iter().map(|&m| (m / n as f64) as f32).collect();
            for l in 0..self.lights as u32 {
                for v in 0..views as u32 {
                    let a = self.angular.row(self.angular_row(l, v));
                    let mut c = [0f32; 3];
                    for (ch, out) in c.iter_mut().enumerate() {
                        let (ao, so) = (self.angular.offset[ch], self.spatial.offset[ch]);
                        *out = dot(&a[ao..ao + self.kp], &mean[so..so + self.kp]);
                    }
                    let d = self.model.decode(c);
                    let w = self.pair_weight(l, 1.0);
                    table[l as usize * views + v as usize] = w * Vec3::from(d);
                }
            }
        } else {
            let step_x = (self.width / 32).max(1);
            let step_y = (self.height / 32).max(1);
            let rows: Vec<usize> = (0..self.height)
                .step_by(step_y as usize)
                .flat_map(|y| {
                    (0..self.width)
                        .step_by(step_x as usize)
                        .map(move |x| (x, y))
                })
                .map(|(x, y)| self.spatial_row(x, y))
                .collect();
            for l in 0..self.lights as u32 {
                for v in 0..views as u32 {
                    let ar = self.angular_row(l, v);
                    let sum: Vec3 = rows
                        .iter()
                        .map(|&sr| Vec3::from(self.texel_rows(ar, sr)))
                        .sum();
                    table[l as usize * views + v as usize] =
                        self.pair_weight(l, 1.0) * sum / rows.len() as f32;
                }
            }
        }
        table
    }
}

/// y += w · x over equal-length rows (lengths are multiples of [`LANES`]).
#[inline(always)]
fn axpy(y: &mut [f32], w: f32, x: &[f32]) {
    for (yc, xc) in y.chunks_exact_mut(LANES).zip(x.chunks_exact(LANES)) {
        for i in 0..LANES {
            yc[i] += w * xc[i];
        }
    }
}

/// x · y over equal-length rows (lengths are multiples of [`LANES`]), in [`LANES`] partial sums.
#[inline(always)]
fn dot(x: &[f32], y: &[f32]) -> f32 {
    let mut acc = [0f32; LANES];
    for (xc, yc) in x.chunks_exact(LANES).zip(y.chunks_exact(LANES)) {
        for i in 0..LANES {
            acc[i] += xc[i] * yc[i];
        }
    }
    acc.iter().sum()
}

/// `k` rounded up to a multiple of [`LANES`].
pub(crate) fn padded(k: usize) -> usize {
    k.div_ceil(LANES) * LANES
}
