//! Roller features straight from the spatial factors (issue 11): a factored file already holds a
//! PCA of its texels, so the feature image needs no slice decoded.

use super::Factors;

impl Factors {
    /// Feature vectors for the Roller analysis, `3·m` values per texel (m = min(`per_channel`, K)
    /// of each channel, channel after channel), row-major with y = 0 the top row: per channel,
    /// the texel's spatial row in the eigenbasis of the Gram matrix AᵀA of that channel's angular
    /// factors, scaled by √λ, largest λ first. Squared distances between two texels' vectors are
    /// the squared distances between their columns of the factored (light·view) matrix, i.e.
    /// over every slice of the file, up to the components left out — the PCA that slice-based
    /// features estimate from a few decoded slices. Logarithmic colour models give it in their
    /// log domain. `None` if an eigen-decomposition fails (then decode slices instead).
    pub fn spatial_features(&self, per_channel: usize) -> Option<(usize, Vec<f32>)> {
        let texels = self.width as usize * self.height as usize;
        let m = per_channel.min(*self.k.iter().min()?).max(1);
        let mut bases = Vec::with_capacity(3);
        for ch in 0..3 {
            let (k, ao) = (self.k[ch], self.angular.offset[ch]);
            let mut gram = faer::Mat::<f64>::zeros(k, k);
            let mut buf = [0f32; super::HALF_MAX];
            for r in 0..self.angular.rows() {
                let a = &self.angular.row_f32(r, &mut buf)[ao..ao + k];
                for i in 0..k {
                    for j in 0..=i {
                        gram[(i, j)] += a[i] as f64 * a[j] as f64;
                    }
                }
            }
            for i in 0..k {
                for j in 0..i {
                    gram[(j, i)] = gram[(i, j)];
                }
            }
            let eig = gram.self_adjoint_eigen(faer::Side::Lower).ok()?;
            let (u, s) = (eig.U(), eig.S().column_vector());
            // Eigenvalues ascend: the last m columns, largest first, scaled by √λ.
            let basis: Vec<Vec<f32>> = (0..m)
                .map(|t| {
                    let c = k - 1 - t;
                    let scale = s[c].max(0.0).sqrt();
                    (0..k).map(|i| (u[(i, c)] * scale) as f32).collect()
                })
                .collect();
            bases.push(basis);
        }
        let channels = 3 * m;
        let mut out = vec![0f32; texels * channels];
        let mut buf = [0f32; super::HALF_MAX];
        for (texel, f) in out.chunks_exact_mut(channels).enumerate() {
            let row = self.spatial.row_f32(texel, &mut buf);
            for (ch, basis) in bases.iter().enumerate() {
                let so = self.spatial.offset[ch];
                let s = &row[so..so + self.k[ch]];
                for (t, w) in basis.iter().enumerate() {
                    f[ch * m + t] = w.iter().zip(s).map(|(w, s)| w * s).sum();
                }
            }
        }
        out.iter().all(|v| v.is_finite()).then_some((channels, out))
    }
}
