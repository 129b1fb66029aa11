//! Dominant eigenvectors of a small symmetric matrix (the D×D covariance of the PCA, D ≤ ~600).
//!
//! Written by hand to avoid a linear-algebra dependency: cyclic Jacobi rotations for small
//! matrices (exact to rounding, every eigenpair), and for larger ones orthogonal (subspace)
//! iteration on a block a little wider than the number of wanted components, finished by a
//! Rayleigh–Ritz step solved with Jacobi.

/// Eigen-decomposition of the symmetric `n×n` row-major matrix `a`.
/// Returns `(values, vectors)` sorted by decreasing value; `vectors[k]` is the k-th unit vector.
pub fn jacobi_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    assert_eq!(a.len(), n * n, "jacobi_eigen: matrix is not n×n");
    let mut m = a.to_vec();
    // v holds eigenvectors as columns: v[row * n + col].
    let mut v = vec![0.0f64; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    let scale: f64 = m
        .iter()
        .map(|x| x * x)
        .sum::<f64>()
        .sqrt()
        .max(f64::MIN_POSITIVE);
    for _sweep in 0..64 {
        let mut off = 0.0f64;
        for p in 0..n {
            for q in p + 1..n {
                off += m[p * n + q] * m[p * n + q];
            }
        }
        if off.sqrt() <= 1e-15 * scale {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = m[p * n + q];
                if apq.abs() <= 1e-300 {
                    continue;
                }
                let app = m[p * n + p];
                let aqq = m[q * n + q];
                // Rotation angle that zeroes m[p][q] (Golub & Van Loan, sym.schur2).
                let tau = (aqq - app) / (2.0 * apq);
                let t = tau.signum() / (tau.abs() + (1.0 + tau * tau).sqrt());
                let t = if tau == 0.0 { 1.0 } else { t };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = t * c;
                for k in 0..n {
                    let mkp = m[k * n + p];
                    let mkq = m[k * n + q];
                    m[k * n + p] = c * mkp - s * mkq;
                    m[k * n + q] = s * mkp + c * mkq;
                }
                for k in 0..n {
                    let mpk = m[p * n + k];
                    let mqk = m[q * n + k];
                    m[p * n + k] = c * mpk - s * mqk;
                    m[q * n + k] = s * mpk + c * mqk;
                }
                for k in 0..n {
                    let vkp = v[k * n + p];
                    let vkq = v[k * n + q];
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| m[y * n + y].total_cmp(&m[x * n + x]).then(x.cmp(&y)));
    let values = order.iter().map(|&k| m[k * n + k]).collect();
    let vectors = order
        .iter()
        .map(|&k| (0..n).map(|row| v[row * n + k]).collect())
        .collect();
    (values, vectors)
}

/// Modified Gram–Schmidt on the columns of the `n×k` row-major block `x`, in place.
/// A column that collapses (linearly dependent) is replaced by a fresh unit basis vector.
fn orthonormalize(x: &mut [f64], n: usize, k: usize) {
    for c in 0..k {
        for pass in 0..2 {
            for prev in 0..c {
                let dot: f64 = (0..n).map(|r| x[r * k + c] * x[r * k + prev]).sum();
                for r in 0..n {
                    x[r * k + c] -= dot * x[r * k + prev];
                }
            }
            let norm: f64 = (0..n)
                .map(|r| x[r * k + c] * x[r * k + c])
                .sum::<f64>()
                .sqrt();
            if norm > 1e-12 {
                for r in 0..n {
                    x[r * k + c] /= norm;
                }
                break;
            }
            if pass == 1 {
                break;
            }
            for r in 0..n {
                x[r * k + c] = if r == (c * 7919) % n { 1.0 } else { 0.0 };
            }
        }
    }
}

/// `y = a · x` for `a` n×n and `x` n×k, both row-major.
fn mat_block(a: &[f64], x: &[f64], n: usize, k: usize) -> Vec<f64> {
    use rayon::prelude::*;
    let mut y = vec![0.0f64; n * k];
    y.par_chunks_mut(k).enumerate().for_each(|(r, out)| {
        let row = &a[r * n..(r + 1) * n];
        for (i, &arc) in row.iter().enumerate() {
            if arc != 0.0 {
                let xi = &x[i * k..(i + 1) * k];
                for (o, &xv) in out.iter_mut().zip(xi) {
                    *o += arc * xv;
                }
            }
        }
    });
    y
}

/// The `count` dominant eigenpairs of the symmetric n×n matrix `a` by orthogonal iteration.
pub fn subspace_eigen(a: &[f64], n: usize, count: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    let count = count.min(n);
    let k = (count + 8).max(2 * count).min(n);
    // Deterministic start block: pseudo-random entries, then orthonormalised.
    let mut x: Vec<f64> = (0..n * k)
        .map(|i| (crate::hash::mix64(i as u64 + 1) >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        .collect();
    orthonormalize(&mut x, n, k);
    let mut last: Vec<f64> = vec![f64::NAN; count];
    let mut result = (Vec::new(), Vec::new());
    for it in 0..1000 {
        let mut y = mat_block(a, &x, n, k);
        orthonormalize(&mut y, n, k);
        x = y;
        if it % 10 != 9 {
            continue;
        }
        // Rayleigh–Ritz: B = Xᵀ A X, rotate X onto B's eigenvectors.
        let ax = mat_block(a, &x, n, k);
        let mut b = vec![0.0f64; k * k];
        for p in 0..k {
            for q in 0..k {
                b[p * k + q] = (0..n).map(|r| x[r * k + p] * ax[r * k + q]).sum();
            }
        }
        for p in 0..k {
            for q in p + 1..k {
                let s = 0.5 * (b[p * k + q] + b[q * k + p]);
                b[p * k + q] = s;
                b[q * k + p] = s;
            }
        }
        let (vals, vecs) = jacobi_eigen(&b, k);
        let mut rotated = vec![0.0f64; n * k];
        for r in 0..n {
            for (c, w) in vecs.iter().enumerate() {
                rotated[r * k + c] = (0..k).map(|q| x[r * k + q] * w[q]).sum();
            }
        }
        x = rotated;
        let top = vals[0].abs().max(f64::MIN_POSITIVE);
        let converged = vals[..count]
            .iter()
            .zip(&last)
            .all(|(v, l)| (v - l).abs() <= 1e-10 * top);
        last = vals[..count].to_vec();
        result = (
            vals[..count].to_vec(),
            (0..count)
                .map(|c| (0..n).map(|r| x[r * k + c]).collect())
                .collect(),
        );
        if converged {
            break;
        }
    }
    result
}

/// The `count` dominant eigenpairs, choosing the method by size.
pub fn top_eigen(a: &[f64], n: usize, count: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    if n <= 128 {
        let (mut v, mut e) = jacobi_eigen(a, n);
        v.truncate(count);
        e.truncate(count);
        (v, e)
    } else {
        subspace_eigen(a, n, count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric matrix Q diag(λ) Qᵀ with a known spectrum; Q from Gram–Schmidt on noise.
    fn known_spectrum(n: usize, lambdas: &[f64]) -> Vec<f64> {
        let mut q: Vec<f64> = (0..n * n)
            .map(|i| {
                (crate::hash::mix64(i as u64 * 31 + 7) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        orthonormalize(&mut q, n, n);
        let mut a = vec![0.0; n * n];
        for r in 0..n {
            for c in 0..n {
                a[r * n + c] = (0..n)
                    .map(|k| q[r * n + k] * lambdas[k] * q[c * n + k])
                    .sum();
            }
        }
        a
    }

    #[test]
    fn jacobi_recovers_known_spectrum() {
        let n = 12;
        let lambdas: Vec<f64> = (0..n).map(|k| 10.0 / (1.0 + k as f64)).collect();
        let a = known_spectrum(n, &lambdas);
        let (vals, vecs) = jacobi_eigen(&a, n);
        for (v, l) in vals.iter().zip(&lambdas) {
            assert!((v - l).abs() < 1e-10, "{v} vs {l}");
        }
        for (val, vec) in vals.iter().zip(&vecs) {
            for r in 0..n {
                let av: f64 = (0..n).map(|c| a[r * n + c] * vec[c]).sum();
                assert!((av - val * vec[r]).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn subspace_iteration_agrees_with_jacobi() {
        let n = 150;
        let lambdas: Vec<f64> = (0..n)
            .map(|k| 100.0 * 0.8f64.powi(k as i32) + 1e-3)
            .collect();
        let a = known_spectrum(n, &lambdas);
        let (sv, svec) = subspace_eigen(&a, n, 6);
        let (jv, jvec) = jacobi_eigen(&a, n);
        for k in 0..6 {
            assert!(
                (sv[k] - jv[k]).abs() < 1e-8 * jv[0],
                "{k}: {} vs {}",
                sv[k],
                jv[k]
            );
            let dot: f64 = svec[k].iter().zip(&jvec[k]).map(|(x, y)| x * y).sum();
            assert!((dot.abs() - 1.0).abs() < 1e-8, "{k}: |dot| = {}", dot.abs());
        }
    }
}
