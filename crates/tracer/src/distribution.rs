//! Piecewise-constant distributions: discrete choice by weight (lights by power) and a 2-D
//! distribution over an image (lat-long environment maps).

use glam::Vec2;

/// A discrete distribution over `n` items proportional to non-negative weights, which doubles as a
/// piecewise-constant density on [0, 1).
#[derive(Clone, Debug)]
pub struct Distribution1D {
    /// Un-normalised weights.
    func: Vec<f32>,
    /// Cumulative distribution, `cdf[0] = 0`, `cdf[n] = 1`.
    cdf: Vec<f32>,
    /// Sum of the weights.
    total: f32,
}

impl Distribution1D {
    /// A distribution proportional to `weights`. Negative or non-finite weights count as zero; when
    /// every weight is zero the distribution is uniform.
    pub fn new(weights: &[f32]) -> Distribution1D {
        let func: Vec<f32> = weights
            .iter()
            .map(|&w| if w.is_finite() && w > 0.0 { w } else { 0.0 })
            .collect();
        let n = func.len();
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0f32);
        // Accumulate in f64 so long lists of small weights keep their precision.
        let mut acc = 0.0f64;
        for &w in &func {
            acc += w as f64;
            cdf.push(acc as f32);
        }
        let total = acc as f32;
        if total > 0.0 {
            for c in cdf.iter_mut() {
                *c /= total;
            }
        } else {
            for (i, c) in cdf.iter_mut().enumerate() {
                *c = i as f32 / n.max(1) as f32;
            }
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        Distribution1D { func, cdf, total }
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.func.len()
    }

    /// True when there is nothing to choose.
    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    /// Sum of the weights.
    pub fn total(&self) -> f32 {
        self.total
    }

    /// The cumulative distribution, `len() + 1` values from 0 to 1 (for flattened copies).
    pub(crate) fn cdf(&self) -> &[f32] {
        &self.cdf
    }

    /// The probability of choosing item `i`.
    pub fn pmf(&self, i: usize) -> f32 {
        cdf_pmf(&self.cdf, i)
    }

    /// Chooses an item for `u` in [0, 1); returns (index, probability, `u` re-scaled to [0, 1)
    /// within the chosen item so it can be reused).
    pub fn sample_discrete(&self, u: f32) -> (usize, f32, f32) {
        cdf_sample(&self.cdf, u)
    }

    /// Samples the piecewise-constant density on [0, 1): returns (x, density at x, cell index).
    pub fn sample_continuous(&self, u: f32) -> (f32, f32, usize) {
        let n = self.func.len().max(1);
        let (i, p, rest) = self.sample_discrete(u);
        let x = (i as f32 + rest) / n as f32;
        (x, p * n as f32, i)
    }

    /// Density of [`Self::sample_continuous`] at `x` in [0, 1).
    pub fn density(&self, x: f32) -> f32 {
        cdf_density(&self.cdf, x)
    }
}

// The three operations below work on a bare CDF (n + 1 values from 0 to 1), so flattened copies of
// distributions (the BTF sampler's per-view tables) share the arithmetic of `Distribution1D`
// bit for bit instead of restating it.

/// The probability of item `i` under `cdf` (0 outside it).
#[inline(always)]
pub(crate) fn cdf_pmf(cdf: &[f32], i: usize) -> f32 {
    match (cdf.get(i), cdf.get(i + 1)) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    }
}

/// [`Distribution1D::sample_discrete`] over `cdf`: (index, probability, `u` re-scaled within it).
#[inline(always)]
pub(crate) fn cdf_sample(cdf: &[f32], u: f32) -> (usize, f32, f32) {
    let n = cdf.len().saturating_sub(1);
    // Largest i with cdf[i] <= u.
    let i = cdf
        .partition_point(|&c| c <= u)
        .saturating_sub(1)
        .min(n.saturating_sub(1));
    let p = cdf_pmf(cdf, i);
    let rest = if p > 0.0 {
        ((u - cdf[i]) / p).clamp(0.0, 1.0 - f32::EPSILON)
    } else {
        0.0
    };
    (i, p, rest)
}

/// [`Distribution1D::density`] over `cdf`, at `x` in [0, 1).
#[inline(always)]
pub(crate) fn cdf_density(cdf: &[f32], x: f32) -> f32 {
    let n = cdf.len().saturating_sub(1);
    if n == 0 {
        return 0.0;
    }
    let i = ((x * n as f32) as usize).min(n - 1);
    cdf_pmf(cdf, i) * n as f32
}

/// A piecewise-constant density on [0, 1)² over a `width × height` grid of weights (row-major,
/// row 0 at v = 0).
#[derive(Clone, Debug)]
pub struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution proportional to `weights[y * width + x]`.
    pub fn new(weights: &[f32], width: usize, height: usize) -> Distribution2D {
        let rows: Vec<Distribution1D> = (0..height)
            .map(|y| Distribution1D::new(&weights[y * width..(y + 1) * width]))
            .collect();
        let marginal = Distribution1D::new(&rows.iter().map(|r| r.total()).collect::<Vec<_>>());
        Distribution2D { rows, marginal }
    }

    /// The distribution over rows and each row's distribution (for flattened copies).
    pub(crate) fn parts(&self) -> (&Distribution1D, &[Distribution1D]) {
        (&self.marginal, &self.rows)
    }

    /// Samples a point in [0, 1)² and returns it with its density.
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (v, pv, row) = self.marginal.sample_continuous(u.y);
        let (x, pu, _) = self.rows[row].sample_continuous(u.x);
        (Vec2::new(x, v), pv * pu)
    }

    /// Density at a point of [0, 1)².
    pub fn density(&self, p: Vec2) -> f32 {
        let h = self.rows.len();
        if h == 0 {
            return 0.0;
        }
        let row = ((p.y * h as f32) as usize).min(h - 1);
        self.marginal.density(p.y) * self.rows[row].density(p.x)
    }
}

/// A discrete distribution sampled in constant time by Walker's alias method (Vose's
/// construction): one table entry per item, so a choice among 10⁶ lights touches two cache lines
/// instead of the ~20 of a binary search. It takes a full 32-bit uniform so that each item's
/// probability is resolved to 2⁻³² rather than to the 2⁻²⁴ of an `f32` in [0, 1).
#[derive(Clone, Debug)]
pub struct AliasTable {
    /// Per bucket: the threshold (of 2³²) below which the bucket's own item is chosen, the alias
    /// chosen otherwise, and the probabilities of both.
    entries: Vec<AliasEntry>,
}

#[derive(Clone, Copy, Debug)]
struct AliasEntry {
    threshold: u32,
    alias: u32,
    pmf: f32,
    /// The alias's probability, kept here so that a choice reads one entry.
    alias_pmf: f32,
}

impl AliasTable {
    /// A table proportional to `weights` (negative or non-finite weights count as zero; all zero
    /// gives the uniform distribution).
    pub fn new(weights: &[f32]) -> AliasTable {
        let n = weights.len();
        let clean: Vec<f64> = weights
            .iter()
            .map(|&w| {
                if w.is_finite() && w > 0.0 {
                    w as f64
                } else {
                    0.0
                }
            })
            .collect();
        let total: f64 = clean.iter().sum();
        let p: Vec<f64> = if total > 0.0 {
            clean.iter().map(|w| w / total).collect()
        } else {
            vec![1.0 / n.max(1) as f64; n]
        };
        let mut scaled: Vec<f64> = p.iter().map(|q| q * n as f64).collect();
        let mut entries: Vec<AliasEntry> = p
            .iter()
            .enumerate()
            .map(|(i, &q)| AliasEntry {
                threshold: u32::MAX,
                alias: i as u32,
                pmf: q as f32,
                alias_pmf: q as f32,
            })
            .collect();
        let (mut small, mut large): (Vec<usize>, Vec<usize>) =
            (0..n).partition(|&i| scaled[i] < 1.0);
        while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
            small.pop();
            entries[s].threshold = (scaled[s] * 4_294_967_296.0).min(u32::MAX as f64) as u32;
            entries[s].alias = l as u32;
            scaled[l] -= 1.0 - scaled[s];
            if scaled[l] < 1.0 {
                large.pop();
                small.push(l);
            }
        }
        // What is left has (up to round-off) probability one of keeping its own item.
        let pmfs: Vec<f32> = entries.iter().map(|e| e.pmf).collect();
        for e in &mut entries {
            e.alias_pmf = pmfs[e.alias as usize];
        }
        AliasTable { entries }
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when there is nothing to choose.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The probability of choosing item `i`.
    pub fn pmf(&self, i: usize) -> f32 {
        self.entries.get(i).map_or(0.0, |e| e.pmf)
    }

    /// The bucket `u` falls in: the item [`Self::sample`] chooses unless it takes the bucket's
    /// alias (so a caller can ask for the item's data early).
    #[inline]
    pub fn bucket(&self, u: u32) -> usize {
        ((u as u64 * self.entries.len() as u64) >> 32) as usize
    }

    /// Chooses an item for 32 uniform bits `u`; returns (index, probability).
    #[inline]
    pub fn sample(&self, u: u32) -> Option<(usize, f32)> {
        let n = self.entries.len() as u64;
        if n == 0 {
            return None;
        }
        // The high part of u·n picks the bucket, the low part (rescaled) decides within it.
        let x = u as u64 * n;
        let bucket = (x >> 32) as usize;
        let frac = x as u32;
        let e = self.entries[bucket];
        Some(if frac < e.threshold || e.threshold == u32::MAX {
            (bucket, e.pmf)
        } else {
            (e.alias as usize, e.alias_pmf)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn discrete_sampling_matches_pmf(ws in proptest::collection::vec(0.0f32..10.0, 1..12)) {
            let d = Distribution1D::new(&ws);
            let total: f32 = ws.iter().sum();
            let mut counts = vec![0usize; ws.len()];
            let n = 4000;
            for k in 0..n {
                let (i, p, rest) = d.sample_discrete((k as f32 + 0.5) / n as f32);
                prop_assert!((0.0..1.0).contains(&rest));
                prop_assert!(p > 0.0);
                counts[i] += 1;
            }
            for (i, &w) in ws.iter().enumerate() {
                let expect = if total > 0.0 { w / total } else { 1.0 / ws.len() as f32 };
                prop_assert!((d.pmf(i) - expect).abs() < 1e-4);
                // Stratified u: each count is within one of n·pmf.
                prop_assert!(((counts[i] as f32) - expect * n as f32).abs() <= 1.5);
            }
        }
    }

    proptest! {
        /// The probability with which the alias table chooses each item, summed exactly over
        /// its buckets, is the item's weight share, and is what it reports.
        #[test]
        fn alias_table_chooses_by_weight(ws in proptest::collection::vec(0.0f32..10.0, 1..40)) {
            let t = AliasTable::new(&ws);
            let total: f64 = ws.iter().map(|&w| w as f64).sum();
            let n = ws.len();
            let mut chosen = vec![0.0f64; n];
            for (b, e) in t.entries.iter().enumerate() {
                let own = if e.threshold == u32::MAX { 1.0 } else { e.threshold as f64 / 4_294_967_296.0 };
                chosen[b] += own / n as f64;
                chosen[e.alias as usize] += (1.0 - own) / n as f64;
            }
            for i in 0..n {
                let expect = if total > 0.0 { ws[i] as f64 / total } else { 1.0 / n as f64 };
                prop_assert!((chosen[i] - expect).abs() < 1e-6, "item {}: {} vs {}", i, chosen[i], expect);
                prop_assert!((t.pmf(i) as f64 - expect).abs() < 1e-6);
            }
            // And `sample` implements that table: evenly spread u land in proportion.
            let m = 20_000u64;
            let mut counts = vec![0u64; n];
            for k in 0..m {
                let u = ((k as f64 + 0.5) / m as f64 * 4_294_967_296.0) as u32;
                let (i, p) = t.sample(u).unwrap();
                prop_assert!(p > 0.0);
                counts[i] += 1;
            }
            for i in 0..n {
                prop_assert!((counts[i] as f64 / m as f64 - chosen[i]).abs() < 2.0 * n as f64 / m as f64 + 1e-9);
            }
        }
    }

    #[test]
    fn two_d_density_integrates_to_one_and_matches_samples() {
        let (w, h) = (8, 4);
        let weights: Vec<f32> = (0..w * h).map(|i| ((i * 7) % 5) as f32 + 0.5).collect();
        let d = Distribution2D::new(&weights, w, h);
        let mut integral = 0.0;
        for y in 0..h {
            for x in 0..w {
                let p = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                integral += d.density(p) / (w * h) as f32;
            }
        }
        assert!((integral - 1.0).abs() < 1e-4);
        for k in 0..100 {
            let u = Vec2::new((k as f32 * 0.618) % 1.0, (k as f32 + 0.5) / 100.0);
            let (p, pdf) = d.sample(u);
            assert!((pdf - d.density(p)).abs() < 1e-3 * pdf.max(1.0));
        }
    }
}
