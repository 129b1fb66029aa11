//! `btf-trace compress`: a dataset of raw slices → a factored BTF in Bonn's DFMF format.
//!
//! Per colour channel the BTF is an m × n matrix (rows = light + lights · view, columns = texels
//! x + width · y, y = 0 the top row), first mapped to the chosen [`ColorModel`]. A streaming randomized SVD
//! ([`rsvd`]) factorises all three channels together without ever holding a matrix: each pass decodes the
//! slices again, a block at a time and in parallel. The K leading components are written as U (m × K)
//! and S·Vᵀ transposed (n × K) in half precision ([`dfmf`]). Finally the written (half-precision) factors
//! are decoded and compared with the raw slices, per RGB channel.
//!
//! Directions are written in Bonn's azimuth convention whatever the dataset's, converted exactly from
//! the dataset's (`btf.json` `azimuth`): the file needs no sidecar, and a reader that assumes Bonn's
//! convention (btflib, or ours) sees the same physical directions. Values include cos θ_light, as our
//! slices do, and the file says so (cosine flag 1).

pub mod color;
pub mod dfmf;
pub mod rsvd;

pub use color::ColorModel;
pub use dfmf::{DFMF_SIGNATURE, DfmfChannel, DfmfFile};
pub use rsvd::{Factorization, RowSource, RsvdOptions, randomized_svd};

use crate::BtfError;
use crate::convention::AzimuthConvention;
use crate::dataset::SliceSource;
use crate::directions::DirectionSet;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// How many components to keep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rank {
    /// Exactly K per channel.
    Components(usize),
    /// The smallest K (the same for all channels, at most `max_components`) whose relative RMSE on the
    /// error sample is at most `error` in every RGB channel.
    MaxError {
        /// Target relative RMSE, e.g. 0.02.
        error: f64,
        /// Upper bound on K (sets the sketch size).
        max_components: usize,
    },
}

/// Settings of [`compress`].
#[derive(Debug, Clone)]
pub struct CompressOptions {
    /// Components to keep.
    pub rank: Rank,
    /// Colour model of the stored channels.
    pub color_model: ColorModel,
    /// Power iterations of the range finder (each costs two passes over the slices).
    pub power_iterations: usize,
    /// Extra sketch columns beyond K (better accuracy of the K kept).
    pub oversampling: usize,
    /// Seed of the random test matrix (same seed, same factors).
    pub seed: u64,
    /// Slices decoded per block (memory ≈ 12 bytes × texels × block).
    pub block_rows: usize,
    /// Slices compared with the raw ones at the end: `None` = every slice, else that many evenly spread.
    pub error_sample: Option<usize>,
    /// Slices used to choose K under [`Rank::MaxError`] (evenly spread).
    pub selection_sample: usize,
}

impl Default for CompressOptions {
    fn default() -> Self {
        CompressOptions {
            rank: Rank::Components(16),
            color_model: ColorModel::Rgb,
            power_iterations: 2,
            oversampling: 8,
            seed: 1,
            block_rows: 128,
            error_sample: None,
            selection_sample: 256,
        }
    }
}

/// What [`compress`] did.
#[derive(Debug, Clone)]
pub struct CompressReport {
    /// Components kept per channel.
    pub components: Vec<usize>,
    /// The colour model.
    pub color_model: ColorModel,
    /// Relative RMSE ‖raw − decoded‖ / ‖raw‖ per RGB channel, decoded from the stored factors.
    pub relative_rmse: [f64; 3],
    /// Slices the error was measured on.
    pub error_slices: usize,
    /// Slices in the dataset.
    pub slices: usize,
    /// Bytes of the decoded dataset as the slice cache holds it.
    pub decoded_bytes: u64,
    /// Bytes of the dataset's files.
    pub input_bytes: u64,
    /// Bytes of the factored file.
    pub output_bytes: u64,
    /// Whether every channel is stored in half precision.
    pub half_precision: bool,
    /// The error target, when K was chosen by it, and whether it was reached.
    pub target: Option<(f64, bool)>,
    /// Time of the factorisation (passes over the slices).
    pub factor_time: Duration,
    /// Time of choosing K and measuring the error.
    pub measure_time: Duration,
}

impl std::fmt::Display for CompressReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let k = &self.components;
        let ks = if k.iter().all(|&x| x == k[0]) {
            format!("K = {} per channel", k[0])
        } else {
            format!("K = {k:?}")
        };
        writeln!(
            f,
            "DFMF, colour model {}, {ks}, {}",
            self.color_model,
            if self.half_precision {
                "half precision"
            } else {
                "half/float precision (some factors exceed half range)"
            }
        )?;
        if let Some((e, reached)) = self.target {
            writeln!(
                f,
                "target relative RMSE {e}: {}",
                if reached {
                    "reached with the smallest K on the selection sample"
                } else {
                    "NOT reached; raise --max-components"
                }
            )?;
        }
        let which = if self.error_slices == self.slices {
            format!("all {} slices", self.slices)
        } else {
            format!(
                "{} of {} slices, evenly spread",
                self.error_slices, self.slices
            )
        };
        let [r, g, b] = self.relative_rmse;
        writeln!(
            f,
            "relative RMSE vs raw ({which}): R {r:.4}, G {g:.4}, B {b:.4}"
        )?;
        let mb = |x: u64| x as f64 / (1 << 20) as f64;
        writeln!(
            f,
            "size: {:.1} MiB decoded, {:.1} MiB on disk -> {:.2} MiB ({:.0}x smaller than decoded, {:.0}x than the files)",
            mb(self.decoded_bytes),
            mb(self.input_bytes),
            mb(self.output_bytes),
            self.decoded_bytes as f64 / self.output_bytes.max(1) as f64,
            self.input_bytes as f64 / self.output_bytes.max(1) as f64
        )?;
        write!(
            f,
            "time: {:.1} s (factorising {:.1} s, choosing K and measuring {:.1} s)",
            (self.factor_time + self.measure_time).as_secs_f64(),
            self.factor_time.as_secs_f64(),
            self.measure_time.as_secs_f64()
        )
    }
}

/// The stages [`compress`] reports progress for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Passes of the randomized SVD.
    Factorising,
    /// Choosing K for an error target.
    Choosing,
    /// Comparing the stored factors with the raw slices.
    Measuring,
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Stage::Factorising => "factorising",
            Stage::Choosing => "choosing K",
            Stage::Measuring => "measuring",
        })
    }
}

/// The largest K a dataset allows: the rank bound min(slices, texels).
pub fn rank_bound(src: &dyn SliceSource) -> usize {
    src.slice_count()
        .min(src.width() as usize * src.height() as usize)
}

/// Factorises `src` and returns the file to write with a report (whose `output_bytes` is the file's
/// size). `progress(stage, done, total)` is called as work completes.
pub fn compress(
    src: &dyn SliceSource,
    opts: &CompressOptions,
    progress: &(dyn Fn(Stage, u64, u64) + Sync),
) -> Result<(DfmfFile, CompressReport), BtfError> {
    let bound = rank_bound(src);
    let (k_max, target) = match opts.rank {
        Rank::Components(k) => (k, None),
        Rank::MaxError {
            error,
            max_components,
        } => {
            if !(error > 0.0 && error < 1.0) {
                return Err(BtfError::Options(format!(
                    "--max-error {error}: the relative RMSE target must be in (0, 1), e.g. 0.02"
                )));
            }
            (max_components.min(bound), Some(error))
        }
    };
    if k_max == 0 || k_max > bound {
        return Err(BtfError::Options(format!(
            "{} components requested: K must be between 1 and {bound} (the rank bound of {}: \
             min({} slices, {} texels))",
            k_max,
            src.root().display(),
            src.slice_count(),
            src.width() as u64 * src.height() as u64
        )));
    }
    let rows = SliceRows::new(src, opts.color_model);
    let m = src.slice_count();
    let t0 = Instant::now();
    let total = (rsvd::passes(opts.power_iterations) * m) as u64;
    let done = std::sync::atomic::AtomicU64::new(0);
    let step = |n: usize| {
        let d = done.fetch_add(n as u64, std::sync::atomic::Ordering::Relaxed) + n as u64;
        progress(Stage::Factorising, d, total);
    };
    let rsvd_opts = RsvdOptions {
        sketch: k_max + opts.oversampling,
        power_iterations: opts.power_iterations,
        seed: opts.seed,
        block_rows: opts.block_rows,
    };
    let factors = randomized_svd(&rows, &rsvd_opts, &step)?;
    let factor_time = t0.elapsed();

    let t1 = Instant::now();
    let (k, reached) = match target {
        None => (k_max, None),
        Some(e) => {
            let sample = spread(m, opts.selection_sample);
            let err = |k: usize| -> Result<f64, BtfError> {
                let f: Vec<(MatRef<f32>, MatRef<f32>)> = factors
                    .iter()
                    .map(|f| (f.u.as_ref().subcols(0, k), f.sxv.as_ref().subcols(0, k)))
                    .collect();
                let r = measure(&rows, &f, &sample, opts.block_rows, &|d| {
                    progress(Stage::Choosing, d, sample.len() as u64)
                })?;
                Ok(r.iter().cloned().fold(0.0, f64::max))
            };
            if err(k_max)? > e {
                (k_max, Some(false))
            } else {
                let (mut lo, mut hi) = (1, k_max);
                while lo < hi {
                    let mid = (lo + hi) / 2;
                    if err(mid)? <= e {
                        hi = mid;
                    } else {
                        lo = mid + 1;
                    }
                }
                (lo, Some(true))
            }
        }
    };

    let channels: Vec<DfmfChannel> = factors
        .iter()
        .map(|f| DfmfChannel {
            components: k,
            sigma: f.sigma[..k].to_vec(),
            u: row_major(f.u.as_ref().subcols(0, k)),
            sxv: row_major(f.sxv.as_ref().subcols(0, k)),
        })
        .collect();
    let file = DfmfFile {
        measurement_setup: "btf-trace compress".into(),
        ppmm: 0.0,
        cosine_flag: 1,
        xml: format!(
            "<btf-trace-compress source=\"{}\" format=\"{}\" color_model=\"{}\" components=\"{k}\" \
             power_iterations=\"{}\" oversampling=\"{}\" seed=\"{}\" azimuth=\"bonn\"/>",
            xml_escape(
                &src.root()
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default()
            ),
            xml_escape(&src.format_name()),
            opts.color_model.id(),
            opts.power_iterations,
            opts.oversampling,
            opts.seed
        ),
        channel_names: opts
            .color_model
            .channel_names()
            .iter()
            .map(|s| s.to_string())
            .collect(),
        lights: bonn_radians(src.lights(), src.convention()),
        views: bonn_radians(src.views(), src.convention()),
        width: src.width(),
        height: src.height(),
        color_model: opts.color_model.id(),
        color_mean: [0.0; 3],
        color_transform: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        channels,
    };
    file.validate()?;

    // The error of what a reader will decode: the factors rounded to their stored precision.
    let stored: Vec<(Mat<f32>, Mat<f32>)> = file
        .channels
        .iter()
        .map(|c| {
            let s = c.as_stored();
            let (n, k) = (src.width() as usize * src.height() as usize, s.components);
            (
                Mat::from_fn(m, k, |i, j| s.u[i * k + j]),
                Mat::from_fn(n, k, |i, j| s.sxv[i * k + j]),
            )
        })
        .collect();
    let sample = match opts.error_sample {
        None => (0..m).collect(),
        Some(s) => spread(m, s),
    };
    let views: Vec<(MatRef<f32>, MatRef<f32>)> = stored
        .iter()
        .map(|(u, s)| (u.as_ref(), s.as_ref()))
        .collect();
    let relative_rmse = measure(&rows, &views, &sample, opts.block_rows, &|d| {
        progress(Stage::Measuring, d, sample.len() as u64)
    })?;
    let report = CompressReport {
        components: file.channels.iter().map(|c| c.components).collect(),
        color_model: opts.color_model,
        relative_rmse,
        error_slices: sample.len(),
        slices: m,
        decoded_bytes: (src.slice_bytes() * m) as u64,
        input_bytes: src.size_on_disk(),
        output_bytes: file.byte_size(),
        half_precision: file.channels.iter().all(|c| c.scalar_size() == 2),
        target: target.zip(reached),
        factor_time,
        measure_time: t1.elapsed(),
    };
    Ok((file, report))
}

/// The slices of a dataset as the rows of three matrices (one per stored channel).
struct SliceRows<'a> {
    src: &'a dyn SliceSource,
    model: ColorModel,
}

impl<'a> SliceRows<'a> {
    fn new(src: &'a dyn SliceSource, model: ColorModel) -> Self {
        SliceRows { src, model }
    }

    /// Decodes the slice of row `r` (= light + lights · view) and checks its size.
    fn slice(&self, r: usize) -> Result<crate::slice::Slice, BtfError> {
        let nl = self.src.lights().len();
        let (l, v) = ((r % nl) as u32, (r / nl) as u32);
        let s = self.src.decode(l, v)?;
        if s.width() != self.src.width() || s.height() != self.src.height() {
            return Err(BtfError::SliceMismatch {
                path: self
                    .src
                    .slice_path(l, v)
                    .unwrap_or_else(|| self.src.root().to_path_buf()),
                expected: format!("{}×{}", self.src.width(), self.src.height()),
                got: format!("{}×{}", s.width(), s.height()),
            });
        }
        Ok(s)
    }
}

impl RowSource for SliceRows<'_> {
    fn rows(&self) -> usize {
        self.src.slice_count()
    }
    fn cols(&self) -> usize {
        self.src.width() as usize * self.src.height() as usize
    }
    fn channels(&self) -> usize {
        3
    }
    fn fill(&self, start: usize, count: usize, out: &mut [Vec<f32>]) -> Result<(), BtfError> {
        let n = self.cols();
        let [a, b, c] = out else {
            unreachable!("three channels")
        };
        a[..n * count]
            .par_chunks_mut(n)
            .zip(b[..n * count].par_chunks_mut(n))
            .zip(c[..n * count].par_chunks_mut(n))
            .enumerate()
            .try_for_each(|(j, ((a, b), c))| {
                let s = self.slice(start + j)?;
                for t in 0..n {
                    let v = self.model.forward(s.texel_at(t * 3));
                    (a[t], b[t], c[t]) = (v[0], v[1], v[2]);
                }
                Ok(())
            })
    }
}

/// Relative RMSE per RGB channel of the slices `rows` against the factors `f` (per stored channel:
/// U rows × K, S·V texels × K). `progress(done)` counts slices.
fn measure(
    src: &SliceRows,
    f: &[(MatRef<f32>, MatRef<f32>)],
    rows: &[usize],
    block_rows: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<[f64; 3], BtfError> {
    let n = src.cols();
    let b = block_rows.clamp(1, rows.len().max(1));
    let (mut err, mut reference) = ([0f64; 3], [0f64; 3]);
    let mut decoded: Vec<Mat<f32>> = (0..3).map(|_| Mat::zeros(n, b)).collect();
    let mut done = 0u64;
    for block in rows.chunks(b) {
        // Decoded stored channels, texels × slices: SxV (n × K) · U[rows]ᵀ (K × count).
        for (c, (u, sxv)) in f.iter().enumerate() {
            let ut = Mat::from_fn(u.ncols(), block.len(), |k, j| u[(block[j], k)]);
            matmul(
                decoded[c].as_mut().subcols_mut(0, block.len()),
                Accum::Replace,
                *sxv,
                ut.as_ref(),
                1.0,
                Par::rayon(0),
            );
        }
        let sums: Vec<([f64; 3], [f64; 3])> = block
            .par_iter()
            .enumerate()
            .map(|(j, &r)| -> Result<([f64; 3], [f64; 3]), BtfError> {
                let s = src.slice(r)?;
                let cols = [0, 1, 2].map(|c| &decoded[c].col_as_slice(j)[..n]);
                let (mut e, mut q) = ([0f64; 3], [0f64; 3]);
                for (t, ((&x, &y), &z)) in cols[0].iter().zip(cols[1]).zip(cols[2]).enumerate() {
                    let raw = s.texel_at(t * 3);
                    let got = src.model.inverse([x, y, z]);
                    for c in 0..3 {
                        e[c] += ((raw[c] - got[c]) as f64).powi(2);
                        q[c] += (raw[c] as f64).powi(2);
                    }
                }
                Ok((e, q))
            })
            .collect::<Result<_, _>>()?;
        for (e, q) in sums {
            for c in 0..3 {
                err[c] += e[c];
                reference[c] += q[c];
            }
        }
        done += block.len() as u64;
        progress(done);
    }
    Ok(std::array::from_fn(|c| {
        if reference[c] > 0.0 {
            (err[c] / reference[c]).sqrt()
        } else {
            err[c].sqrt()
        }
    }))
}

/// `count` indices spread evenly over 0..m (all of them when count ≥ m).
fn spread(m: usize, count: usize) -> Vec<usize> {
    if count >= m {
        return (0..m).collect();
    }
    let count = count.max(1);
    (0..count).map(|i| (2 * i + 1) * m / (2 * count)).collect()
}

/// A column-major faer matrix as a row-major vector.
fn row_major(a: MatRef<f32>) -> Vec<f32> {
    let mut v = Vec::with_capacity(a.nrows() * a.ncols());
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            v.push(a[(i, j)]);
        }
    }
    v
}

/// (θ, φ) in radians, Bonn's convention, φ in [−π, π) as btflib writes it.
///
/// A dataset azimuth φ_d relates to the geometric azimuth φ_g of the texture frame by
/// φ_d = (mirrored ? −φ_g : φ_g) + offset (see [`AzimuthConvention`]); Bonn's is φ_b = 180° − φ_g.
pub fn bonn_radians(set: &DirectionSet, conv: AzimuthConvention) -> Vec<(f32, f32)> {
    set.angles_deg()
        .iter()
        .map(|&(t, p)| {
            let p = p as f64;
            let phi_b = if conv == AzimuthConvention::BONN || t == 0.0 {
                p
            } else {
                let d = p - conv.offset_deg as f64;
                let g = if conv.mirrored { -d } else { d };
                180.0 - g
            };
            let phi_b = (phi_b + 180.0).rem_euclid(360.0) - 180.0;
            ((t as f64).to_radians() as f32, phi_b.to_radians() as f32)
        })
        .collect()
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests;
