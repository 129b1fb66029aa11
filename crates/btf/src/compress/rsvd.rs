//! A streaming randomized SVD (Halko, Martinsson & Tropp 2011, Algorithms 4.4 and 5.1) of matrices that
//! are only ever seen a block of rows at a time.
//!
//! The m × n matrix A (one per channel, all sharing one row source) is never held: each pass asks the
//! [`RowSource`] for blocks of rows, so memory is O((m + n) · l) for a sketch of l columns plus one block.
//! The range finder multiplies A by a Gaussian n × l matrix Ω, then runs `power_iterations` rounds of
//! Z = Aᵀ Q, Q = orth(A · orth(Z)), re-orthonormalising (Householder QR) after every product so that the
//! small singular directions are not lost to rounding. A last pass forms Bᵀ = Aᵀ Q (n × l), whose thin
//! SVD gives A ≈ (Q V_B) Σ U_Bᵀ. Passes over A: 2 + 2 · `power_iterations`. The dense parts (products,
//! QR, SVD) are faer's.

use crate::BtfError;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};

/// A matrix per channel, all with the same shape, delivered as blocks of consecutive rows.
pub trait RowSource: Sync {
    /// Rows m (for a BTF: the light × view pairs).
    fn rows(&self) -> usize;
    /// Columns n (for a BTF: the texels).
    fn cols(&self) -> usize;
    /// Number of matrices (channels).
    fn channels(&self) -> usize;
    /// Writes rows `start..start + count` of every channel, transposed: `out[c]` is n × count,
    /// column-major, so column j is row `start + j` of channel c as one contiguous run.
    fn fill(&self, start: usize, count: usize, out: &mut [Vec<f32>]) -> Result<(), BtfError>;
}

/// Settings of [`randomized_svd`].
#[derive(Debug, Clone, Copy)]
pub struct RsvdOptions {
    /// Sketch size l (target rank + oversampling); clamped to min(m, n).
    pub sketch: usize,
    /// Power iterations (each costs two passes over A).
    pub power_iterations: usize,
    /// Seed of the Gaussian test matrix.
    pub seed: u64,
    /// Rows per block (memory: channels × n × block_rows floats).
    pub block_rows: usize,
}

/// A rank-l factorisation of one channel: A ≈ U · diag(σ) · Vᵀ with U = `u` and V · diag(σ) = `sxv`.
#[derive(Debug, Clone)]
pub struct Factorization {
    /// Singular values, non-increasing.
    pub sigma: Vec<f32>,
    /// Left singular vectors, m × l (orthonormal columns).
    pub u: Mat<f32>,
    /// Right singular vectors scaled by σ, n × l.
    pub sxv: Mat<f32>,
    /// ‖A‖_F², accumulated in f64 during the last pass.
    pub frobenius2: f64,
}

impl Factorization {
    /// Estimated ‖A − A_k‖_F / ‖A‖_F of the best rank-k part of this sketch: √(‖A‖² − Σ_{i<k} σ_i²) / ‖A‖.
    pub fn relative_residual(&self, k: usize) -> f64 {
        if self.frobenius2 <= 0.0 {
            return 0.0;
        }
        let kept: f64 = self.sigma.iter().take(k).map(|&s| (s as f64).powi(2)).sum();
        ((self.frobenius2 - kept).max(0.0) / self.frobenius2).sqrt()
    }
}

/// The passes over the source, for progress: rows delivered so far out of `total`.
pub fn passes(power_iterations: usize) -> usize {
    2 + 2 * power_iterations
}

/// Factorises every channel of `src` with a sketch of `opts.sketch` columns. `progress(rows)` is called
/// after every block with the number of rows delivered in that block.
pub fn randomized_svd(
    src: &dyn RowSource,
    opts: &RsvdOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Factorization>, BtfError> {
    let (m, n, nc) = (src.rows(), src.cols(), src.channels());
    if m == 0 || n == 0 || nc == 0 {
        return Err(BtfError::Options(format!(
            "cannot factorise an empty matrix ({m} × {n}, {nc} channels)"
        )));
    }
    let l = opts.sketch.clamp(1, m.min(n));
    let par = Par::rayon(0);
    let omega = gaussian(n, l, opts.seed);

    // Y = A Ω (m × l per channel), then Q = orth(Y).
    let mut q: Vec<Mat<f32>> = (0..nc).map(|_| Mat::zeros(m, l)).collect();
    let rhs: Vec<MatRef<f32>> = (0..nc).map(|_| omega.as_ref()).collect();
    times_right(src, &rhs, &mut q, opts.block_rows, par, progress)?;
    for y in &mut q {
        *y = orth(y.as_ref());
    }
    for _ in 0..opts.power_iterations {
        let mut z: Vec<Mat<f32>> = (0..nc).map(|_| Mat::zeros(n, l)).collect();
        transpose_times(src, &q, &mut z, None, opts.block_rows, par, progress)?;
        let w: Vec<Mat<f32>> = z.iter().map(|z| orth(z.as_ref())).collect();
        let rhs: Vec<MatRef<f32>> = w.iter().map(|w| w.as_ref()).collect();
        times_right(src, &rhs, &mut q, opts.block_rows, par, progress)?;
        for y in &mut q {
            *y = orth(y.as_ref());
        }
    }
    // Bᵀ = Aᵀ Q (n × l) and ‖A‖_F².
    let mut bt: Vec<Mat<f32>> = (0..nc).map(|_| Mat::zeros(n, l)).collect();
    let mut frob = vec![0f64; nc];
    transpose_times(
        src,
        &q,
        &mut bt,
        Some(&mut frob),
        opts.block_rows,
        par,
        progress,
    )?;

    let mut out = Vec::with_capacity(nc);
    for c in 0..nc {
        // Bᵀ = U_b Σ V_bᵀ  ⇒  A ≈ Q B = (Q V_b) Σ U_bᵀ.
        let svd = bt[c].thin_svd().map_err(|e| {
            BtfError::Options(format!(
                "the SVD of the {n} × {l} sketch did not converge ({e:?})"
            ))
        })?;
        let sigma: Vec<f32> = (0..l).map(|i| svd.S().column_vector()[i]).collect();
        let mut u = Mat::zeros(m, l);
        matmul(u.as_mut(), Accum::Replace, q[c].as_ref(), svd.V(), 1.0, par);
        let sxv = Mat::from_fn(n, l, |i, j| svd.U()[(i, j)] * sigma[j]);
        out.push(Factorization {
            sigma,
            u,
            sxv,
            frobenius2: frob[c],
        });
    }
    Ok(out)
}

/// The orthonormal Q of a thin Householder QR (stays orthonormal for rank-deficient input).
fn orth(a: MatRef<f32>) -> Mat<f32> {
    a.qr().compute_thin_Q()
}

/// One pass: out[c] (m × l) = A_c · rhs[c] (n × l).
fn times_right(
    src: &dyn RowSource,
    rhs: &[MatRef<f32>],
    out: &mut [Mat<f32>],
    block_rows: usize,
    par: Par,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<(), BtfError> {
    for_each_block(src, block_rows, progress, |start, count, blocks| {
        for (c, b) in blocks.iter().enumerate() {
            let at = MatRef::from_column_major_slice(&b[..src.cols() * count], src.cols(), count);
            matmul(
                out[c].as_mut().subrows_mut(start, count),
                Accum::Replace,
                at.transpose(),
                rhs[c],
                1.0,
                par,
            );
        }
    })
}

/// One pass: out[c] (n × l) = A_cᵀ · left[c] (m × l); optionally also ‖A_c‖_F².
fn transpose_times(
    src: &dyn RowSource,
    left: &[Mat<f32>],
    out: &mut [Mat<f32>],
    mut frob: Option<&mut [f64]>,
    block_rows: usize,
    par: Par,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<(), BtfError> {
    for_each_block(src, block_rows, progress, |start, count, blocks| {
        for (c, b) in blocks.iter().enumerate() {
            let b = &b[..src.cols() * count];
            let at = MatRef::from_column_major_slice(b, src.cols(), count);
            matmul(
                out[c].as_mut(),
                Accum::Add,
                at,
                left[c].as_ref().subrows(start, count),
                1.0,
                par,
            );
            if let Some(f) = frob.as_deref_mut() {
                f[c] += b.iter().map(|&x| (x as f64) * (x as f64)).sum::<f64>();
            }
        }
    })
}

/// Delivers the source block by block to `f(start, count, blocks)`.
fn for_each_block(
    src: &dyn RowSource,
    block_rows: usize,
    progress: &(dyn Fn(usize) + Sync),
    mut f: impl FnMut(usize, usize, &[Vec<f32>]),
) -> Result<(), BtfError> {
    let (m, n) = (src.rows(), src.cols());
    let b = block_rows.clamp(1, m);
    let mut blocks: Vec<Vec<f32>> = (0..src.channels()).map(|_| vec![0f32; n * b]).collect();
    let mut start = 0;
    while start < m {
        let count = b.min(m - start);
        src.fill(start, count, &mut blocks)?;
        f(start, count, &blocks);
        progress(count);
        start += count;
    }
    Ok(())
}

/// An n × l matrix of independent standard normal numbers from `seed` (SplitMix64 + Box–Muller), so
/// the same seed gives the same factors.
fn gaussian(n: usize, l: usize, seed: u64) -> Mat<f32> {
    let mut state = seed ^ 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let mut unit = move || ((next() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64);
    let mut spare: Option<f64> = None;
    Mat::from_fn(n, l, |_, _| {
        if let Some(s) = spare.take() {
            return s as f32;
        }
        let (u1, u2) = (unit(), unit());
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        spare = Some(r * s);
        (r * c) as f32
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A dense matrix per channel, served as rows.
    struct Dense(Vec<Mat<f32>>);

    impl RowSource for Dense {
        fn rows(&self) -> usize {
            self.0[0].nrows()
        }
        fn cols(&self) -> usize {
            self.0[0].ncols()
        }
        fn channels(&self) -> usize {
            self.0.len()
        }
        fn fill(&self, start: usize, count: usize, out: &mut [Vec<f32>]) -> Result<(), BtfError> {
            let n = self.cols();
            for (a, o) in self.0.iter().zip(out.iter_mut()) {
                for j in 0..count {
                    for i in 0..n {
                        o[j * n + i] = a[(start + j, i)];
                    }
                }
            }
            Ok(())
        }
    }

    /// A random m × n matrix of rank r with singular values 2^-i.
    fn low_rank(m: usize, n: usize, r: usize, seed: u64) -> Mat<f32> {
        let a = orth(gaussian(m, r, seed).as_ref());
        let b = orth(gaussian(n, r, seed + 1).as_ref());
        let mut out = Mat::zeros(m, n);
        let s = Mat::from_fn(n, r, |i, j| b[(i, j)] * 0.5f32.powi(j as i32));
        matmul(
            out.as_mut(),
            Accum::Replace,
            a.as_ref(),
            s.transpose(),
            1.0,
            Par::Seq,
        );
        out
    }

    fn reconstruct(f: &Factorization, k: usize) -> Mat<f32> {
        let mut out = Mat::zeros(f.u.nrows(), f.sxv.nrows());
        matmul(
            out.as_mut(),
            Accum::Replace,
            f.u.as_ref().subcols(0, k),
            f.sxv.as_ref().subcols(0, k).transpose(),
            1.0,
            Par::Seq,
        );
        out
    }

    fn max_abs_diff(a: &Mat<f32>, b: &Mat<f32>) -> f32 {
        let mut d = 0f32;
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                d = d.max((a[(i, j)] - b[(i, j)]).abs());
            }
        }
        d
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]

        /// A rank-r matrix is recovered exactly (to f32 rounding) by a sketch of r + 4 columns, the
        /// singular values match a dense SVD, U has orthonormal columns, and the rank-k truncation
        /// equals the dense best rank-k approximation.
        #[test]
        fn low_rank_matrices_are_recovered(
            m in 8usize..40, n in 8usize..60, r in 1usize..6, seed in any::<u64>(),
            block in 1usize..9, q in 0usize..3,
        ) {
            let a = low_rank(m, n, r, seed);
            let opts = RsvdOptions { sketch: r + 4, power_iterations: q, seed: seed ^ 7, block_rows: block };
            let f = randomized_svd(&Dense(vec![a.clone()]), &opts, &|_| {}).unwrap().remove(0);
            prop_assert!(max_abs_diff(&reconstruct(&f, r), &a) < 3e-5); // as below
            let dense = a.thin_svd().unwrap();
            for i in 0..r {
                let (s, d) = (f.sigma[i], dense.S().column_vector()[i]);
                prop_assert!((s - d).abs() < 1e-5, "σ{i}: {s} vs {d}");
            }
            let l = f.u.ncols();
            let mut utu = Mat::zeros(l, l);
            matmul(utu.as_mut(), Accum::Replace, f.u.transpose(), f.u.as_ref(), 1.0, Par::Seq);
            prop_assert!(max_abs_diff(&utu, &Mat::identity(l, l)) < 1e-5);
            // Best rank-k: compare with the dense SVD's truncation.
            let k = (r / 2).max(1);
            let mut want = Mat::zeros(m, n);
            let us = Mat::from_fn(m, k, |i, j| dense.U()[(i, j)] * dense.S().column_vector()[j]);
            matmul(want.as_mut(), Accum::Replace, us.as_ref(), dense.V().subcols(0, k).transpose(), 1.0, Par::Seq);
            // f32 rounding of two orthonormalisations and a small SVD: a few ulp of σ_1 = 1 per
            // entry (seen: 1.0014e-5 at m 11, n 44, r 3), so 3e-5 (250 ulp).
            let d = max_abs_diff(&reconstruct(&f, k), &want);
            prop_assert!(d < 3e-5, "rank-{k} truncation differs from the dense one by {d}");
            // The residual estimate is ~0 at rank r and matches the tail below it. It is
            // sqrt(1 − Σσ²/‖A‖²) with f32 singular values: a relative rounding of ~1e-6 in Σσ²
            // leaves ~1e-3 where the exact value is 0 (seen: 1.02e-3 at m 29, n 30, r 4), so
            // the bound is 3e-3; the tail at k < r (σ_i = 2^-i) is ≥ 0.05, checked to the same bound.
            prop_assert!(f.relative_residual(r) < 3e-3, "{}", f.relative_residual(r));
            let all: f64 = (0..r).map(|i| 0.25f64.powi(i as i32)).sum();
            for k in 0..r {
                let tail: f64 = (k..r).map(|i| 0.25f64.powi(i as i32)).sum();
                let want = (tail / all).sqrt();
                let got = f.relative_residual(k);
                prop_assert!((got - want).abs() < 3e-3, "k {k}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn full_rank_sketch_is_exact_for_any_matrix() {
        // A general (full-rank) matrix with l = min(m, n): the sketch spans everything.
        let (m, n) = (12, 30);
        let a = gaussian(m, n, 3);
        let b = Mat::from_fn(m, n, |i, j| a[(i, j)] + 0.1 * (i + j) as f32);
        let opts = RsvdOptions {
            sketch: 100,
            power_iterations: 1,
            seed: 5,
            block_rows: 5,
        };
        let fs = randomized_svd(&Dense(vec![a.clone(), b.clone()]), &opts, &|_| {}).unwrap();
        assert_eq!(fs[0].u.ncols(), m);
        assert!(max_abs_diff(&reconstruct(&fs[0], m), &a) < 1e-4);
        assert!(max_abs_diff(&reconstruct(&fs[1], m), &b) < 1e-4);
        let dense = b.thin_svd().unwrap();
        for i in 0..m {
            assert!((fs[1].sigma[i] - dense.S().column_vector()[i]).abs() < 1e-4);
        }
    }

    #[test]
    fn the_gaussian_test_matrix_has_unit_variance_and_depends_on_the_seed() {
        let g = gaussian(4000, 3, 11);
        let v: Vec<f32> = (0..3)
            .flat_map(|j| (0..4000).map(move |i| (i, j)))
            .map(|(i, j)| g[(i, j)])
            .collect();
        let mean = v.iter().sum::<f32>() / v.len() as f32;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / v.len() as f32;
        assert!(
            mean.abs() < 0.05 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
        assert_ne!(gaussian(5, 1, 1)[(0, 0)], gaussian(5, 1, 2)[(0, 0)]);
        assert_eq!(gaussian(5, 1, 1)[(3, 0)], gaussian(5, 1, 1)[(3, 0)]);
    }
}
