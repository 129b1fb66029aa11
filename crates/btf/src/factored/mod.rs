//! Evaluation straight from a factored BTF (DESIGN.md §5, issue 11): per colour channel the
//! (light·view) × texel matrix is `A · Sᵀ` with K components, an angular factor row per
//! (light, view) pair and a spatial factor row per texel. Nothing is ever expanded to slices.
//!
//! Layout for the hot loop: every factor row holds the three channels' K values back to back,
//! each padded with zeros to a multiple of 8 (`kp`), f32, and starts on a 64-byte cache line; a
//! channel whose factor is shared by all channels (FMF's spatial or angular side) is stored once
//! and read at offset 0. A side whose values are all exactly IEEE halves (a file stored as
//! half, as Bonn's and `compress`'s are) is held as halves instead where the CPU widens them in
//! registers (F16C, with AVX2 and FMA; K ≤ 32), rows of whole 32-byte steps: the same values
//! in half the bytes (the demo's two materials: 2 MiB → 1 MiB against a 512 KiB L2), and the
//! same f32 arithmetic after the load, so the same results to the bit. Linear colour models blend first — the angular rows by the up to 9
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

/// One cache line of factor values; the storage unit of a [`Side`], so rows are line-aligned
/// (f32 sides) or the storage starts on a line (half sides).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
struct Line([f32; LINE]);

/// Halves per row step of a half side: a row is a whole number of 32-byte half lines, so a row
/// of K = 16 × 3 channels (96 B) touches two cache lines wherever it starts, as a 128-byte
/// line-aligned one would, at three quarters of the bytes (measured: DESIGN.md §12).
const HALF_STEP: usize = 16;
/// Most halves per row of a half side (3 channels × K = 32): half sides exist only for the
/// specialised kernels' sizes.
const HALF_MAX: usize = 96;

/// A row's values widened to f32 ([`Side::row_f32`]), for the code off the hot path.
type RowBuf = [f32; HALF_MAX];

/// One side (angular or spatial) of a factorisation in the hot-loop layout.
#[derive(Debug, Clone)]
pub(crate) struct Side {
    /// Row-major, `stride` values per row: f32, or IEEE halves when `half`.
    lines: Vec<Line>,
    /// Rows held.
    rows: usize,
    /// Values per row: 3·kp, or kp when all channels share the side, rounded up to a line of
    /// f32 (16) or to [`HALF_STEP`] halves.
    pub stride: usize,
    /// Where channel c's kp values start in a row.
    pub offset: [usize; 3],
    /// Whether all channels share this side (stored once).
    pub shared: bool,
    /// Whether the values are held as IEEE halves ([`Side::to_half`]), which only the F16C
    /// kernels read directly.
    half: bool,
    /// Padded components per channel.
    kp: usize,
}

impl Side {
    /// An empty f32 side of `rows` rows, per channel or shared.
    pub fn zeros(rows: usize, kp: usize, shared: bool) -> Side {
        let used = if shared { kp } else { 3 * kp };
        let stride = used.div_ceil(LINE) * LINE;
        Side {
            lines: vec![Line::default(); rows * stride / LINE],
            rows,
            stride,
            offset: if shared { [0; 3] } else { [0, kp, 2 * kp] },
            shared,
            half: false,
            kp,
        }
    }

    /// All values of an f32 side, row-major.
    #[inline(always)]
    pub fn data(&self) -> &[f32] {
        assert!(!self.half, "factored BTF: f32 values of a half side");
        // SAFETY: `Line` is `repr(C)` over `[f32; LINE]`, so the lines are LINE·len contiguous f32.
        unsafe { std::slice::from_raw_parts(self.lines.as_ptr().cast(), self.lines.len() * LINE) }
    }

    /// All values of an f32 side, row-major, for filling.
    pub fn data_mut(&mut self) -> &mut [f32] {
        assert!(!self.half, "factored BTF: f32 values of a half side");
        // SAFETY: as in `data`, with the unique borrow of the lines.
        unsafe {
            std::slice::from_raw_parts_mut(self.lines.as_mut_ptr().cast(), self.lines.len() * LINE)
        }
    }

    /// All values of a half side, row-major, as IEEE half bit patterns.
    #[inline(always)]
    pub fn halves(&self) -> &[u16] {
        assert!(self.half, "factored BTF: halves of an f32 side");
        // SAFETY: a line is 64 bytes of plain data, so 2·LINE contiguous u16 per line (`u16`'s
        // alignment divides the lines').
        unsafe {
            std::slice::from_raw_parts(self.lines.as_ptr().cast(), self.lines.len() * 2 * LINE)
        }
    }

    /// Whether the values are held as halves.
    #[inline(always)]
    pub fn is_half(&self) -> bool {
        self.half
    }

    /// This f32 side held as IEEE halves, if every value (padding included) converts to a half
    /// and back to the same f32 bits — a file stored in half precision, as Bonn's and
    /// `compress`'s are — and `None` otherwise (then nothing may be rounded) or when the rows
    /// are longer than [`HALF_MAX`]. The values are the same, in half the bytes.
    pub fn to_half(&self) -> Option<Side> {
        if self.half {
            return Some(self.clone());
        }
        let used = if self.shared { self.kp } else { 3 * self.kp };
        if used > HALF_MAX {
            return None;
        }
        let stride = used.div_ceil(HALF_STEP) * HALF_STEP;
        let mut side = Side {
            lines: vec![Line::default(); (self.rows * stride).div_ceil(2 * LINE)],
            rows: self.rows,
            stride,
            offset: self.offset,
            shared: self.shared,
            half: true,
            kp: self.kp,
        };
        let data = self.data();
        // SAFETY: as in `halves`, with the unique borrow of the new side's lines.
        let out: &mut [u16] = unsafe {
            std::slice::from_raw_parts_mut(
                side.lines.as_mut_ptr().cast(),
                side.lines.len() * 2 * LINE,
            )
        };
        for r in 0..self.rows {
            let row = &data[r * self.stride..r * self.stride + used];
            for (o, &v) in out[r * stride..r * stride + used].iter_mut().zip(row) {
                let h = half::f16::from_f32(v);
                if h.to_f32().to_bits() != v.to_bits() {
                    return None;
                }
                *o = h.to_bits();
            }
        }
        Some(side)
    }

    /// This side held as f32 (the same values, widened exactly).
    pub fn to_f32(&self) -> Side {
        if !self.half {
            return self.clone();
        }
        let mut side = Side::zeros(self.rows, self.kp, self.shared);
        let stride = side.stride;
        let mut buf = [0f32; HALF_MAX];
        for r in 0..self.rows {
            let row = self.row_f32(r, &mut buf);
            side.data_mut()[r * stride..r * stride + row.len()].copy_from_slice(row);
        }
        side
    }

    /// Rows held.
    #[inline(always)]
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Row `r` of an f32 side.
    #[inline(always)]
    pub fn row(&self, r: usize) -> &[f32] {
        &self.data()[r * self.stride..(r + 1) * self.stride]
    }

    /// Row `r`'s `stride` values as f32: borrowed from an f32 side, widened into `buf` from a
    /// half side (exactly). For the code off the hot path, which the kernels' layouts need not
    /// concern.
    #[inline]
    pub fn row_f32<'a>(&'a self, r: usize, buf: &'a mut RowBuf) -> &'a [f32] {
        if self.half {
            let row = &self.halves()[r * self.stride..(r + 1) * self.stride];
            for (o, &h) in buf.iter_mut().zip(row) {
                *o = half::f16::from_bits(h).to_f32();
            }
            &buf[..self.stride]
        } else {
            &self.data()[r * self.stride..(r + 1) * self.stride]
        }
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

    /// Bytes of the resident factors, as held (halves or f32, [`Factors::half_sides`]).
    pub fn bytes(&self) -> usize {
        self.angular.bytes()
            + self.spatial.bytes()
            + self.cos_light.as_ref().map_or(0, |c| c.len() * 4)
    }

    /// Whether the angular and the spatial side are held as IEEE halves (else f32).
    pub fn half_sides(&self) -> [bool; 2] {
        [self.angular.is_half(), self.spatial.is_half()]
    }

    /// Holds each side whose values are all exactly halves as halves, where the CPU widens them
    /// in registers (AVX2, FMA and F16C, K ≤ 32: [`Kernels::half_supported`]), and reselects
    /// the kernels: the same values and the same f32 arithmetic after the load, so the same
    /// results to the bit, from half the bytes (the factors of the demo's two materials were
    /// 2 MiB against a 512 KiB L2 per core). A side with any other value stays f32.
    pub(crate) fn pack_half(&mut self) {
        if !Kernels::half_supported(self.kp) {
            return;
        }
        if let Some(a) = self.angular.to_half() {
            self.angular = a;
        }
        if let Some(s) = self.spatial.to_half() {
            self.spatial = s;
        }
        self.reselect();
    }

    /// These factors with both sides held as f32 (the same values, the f32 kernels): the
    /// baseline the benchmark and the tests compare the half layout with.
    pub fn to_f32_sides(&self) -> Factors {
        let mut f = self.clone();
        f.angular = f.angular.to_f32();
        f.spatial = f.spatial.to_f32();
        f.reselect();
        f
    }

    /// The kernels for the current layout.
    fn reselect(&mut self) {
        self.kernels = Kernels::select(self.kp, &self.angular, &self.spatial);
    }

    /// The name of the evaluation kernel in use (`"avx2+fma"`, `"avx2+fma+f16c"`, `"portable"`),
    /// for `info` and benchmarks.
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

    /// Asks for the cache lines of the spatial rows of four source texels (a hint: nothing is
    /// read, no value changes). An evaluation's spatial rows depend on the texels alone, so a
    /// caller that knows them when a hit is made can have their misses overlap the work before
    /// the evaluation (a shadow ray), where the kernel could only start them once the light
    /// weights it waits for exist.
    #[inline]
    pub fn prefetch_spatial(&self, texels: &[(u32, u32); 4]) {
        let side = &self.spatial;
        let (base, elem) = if side.is_half() {
            (side.halves().as_ptr() as usize, 2)
        } else {
            (side.data().as_ptr() as usize, 4)
        };
        let bytes = side.stride * elem;
        for &(x, y) in texels {
            let start = base + self.spatial_row(x, y) * bytes;
            // A row of up to 2 lines wherever it starts (every half row of K ≤ 16 × 3 channels,
            // and f32 rows of a single line); longer rows' remaining lines are left to the kernel.
            crate::slice::prefetch_line(start);
            crate::slice::prefetch_line(start + bytes - 1);
        }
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
        let (mut abuf, mut sbuf) = ([0f32; HALF_MAX], [0f32; HALF_MAX]);
        let a = self.angular.row_f32(ar, &mut abuf);
        let (s, kp) = (self.spatial.row_f32(sr, &mut sbuf), self.kp);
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
            let mut buf = [0f32; HALF_MAX];
            for r in 0..n {
                for (m, &v) in mean.iter_mut().zip(self.spatial.row_f32(r, &mut buf)) {
                    *m += v as f64;
                }
            }
            let mean: Vec<f32> = mean.iter().map(|&m| (m / n as f64) as f32).collect();
            for l in 0..self.lights as u32 {
                for v in 0..views as u32 {
                    let a = self.angular.row_f32(self.angular_row(l, v), &mut buf);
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
