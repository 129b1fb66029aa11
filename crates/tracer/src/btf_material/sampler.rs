//! Importance sampling of ω_i for a measured BTF (see the module docs of [`super`]).

use crate::bsdf::luminance;
use crate::distribution::{Distribution2D, cdf_pmf, cdf_sample};
use btf::{Btf, SliceMeans, Weights3};
use glam::{Vec2, Vec3};
use std::f32::consts::TAU;

/// Cos θ bins of the sampling tables (equal solid angle: uniform in cos θ).
const COS_BINS: usize = 16;
/// Azimuth bins of the sampling tables.
const PHI_BINS: usize = 32;
/// Probability of drawing from the uniform hemisphere instead of the tables.
pub(crate) const UNIFORM_FRACTION: f32 = 0.2;

/// Importance sampling of ω_i for a given ω_o from per-view tables of mean reflectance.
pub struct BtfSampler {
    tables: Vec<ViewTable>,
}

/// Floats of one [`ViewTable`]: the marginal CDF over cos θ, then one CDF over φ per cos θ bin.
const TABLE_FLOATS: usize = (COS_BINS + 1) + COS_BINS * (PHI_BINS + 1);

/// One view's [`Distribution2D`] over (φ/2π, cos θ) flattened into one contiguous block of its
/// CDFs (2.2 KB): drawing and the density read one block instead of chasing the pointers of a
/// vector of rows (whose cache misses cost more than the arithmetic). Same values and the same
/// arithmetic as the distribution it copies, so the same points and densities to the bit.
#[derive(Clone)]
struct ViewTable {
    cdf: Box<[f32; TABLE_FLOATS]>,
    /// The density of each cell, (marginal pmf · COS_BINS) · (row pmf · PHI_BINS) worked out
    /// once as [`Distribution2D::density`] works it out per call: a density then reads one value
    /// (one cache line) instead of four from two CDFs on two lines, which missed in the three
    /// views' tables of every mixture density.
    density: Box<[f32; COS_BINS * PHI_BINS]>,
    /// Every CDF non-decreasing and free of NaN (always, but for weights summing beyond f32):
    /// then a draw's cell is the count of CDF values ≤ u, see [`sample_continuous`].
    sorted: bool,
}

impl ViewTable {
    fn new(d: &Distribution2D) -> ViewTable {
        let (marginal, rows) = d.parts();
        let mut cdf = Box::new([0f32; TABLE_FLOATS]);
        let mut at = 0;
        for part in std::iter::once(marginal).chain(rows) {
            let c = part.cdf();
            cdf[at..at + c.len()].copy_from_slice(c);
            at += c.len();
        }
        assert_eq!(at, TABLE_FLOATS, "sampling table of unexpected size");
        let mut t = ViewTable {
            cdf,
            density: Box::new([0f32; COS_BINS * PHI_BINS]),
            sorted: true,
        };
        for r in 0..COS_BINS {
            // `cdf_density`'s arithmetic: the pmf times the bin count, of each CDF, multiplied.
            let m = cdf_pmf(t.marginal(), r) * COS_BINS as f32;
            for c in 0..PHI_BINS {
                t.density[r * PHI_BINS + c] = m * (cdf_pmf(t.row(r), c) * PHI_BINS as f32);
            }
        }
        let sorted = |c: &[f32]| c.windows(2).all(|w| w[0] <= w[1]);
        t.sorted = sorted(t.marginal()) && (0..COS_BINS).all(|r| sorted(t.row(r)));
        t
    }

    #[inline(always)]
    fn marginal(&self) -> &[f32; COS_BINS + 1] {
        self.cdf[..COS_BINS + 1].try_into().expect("marginal CDF")
    }

    #[inline(always)]
    fn row(&self, r: usize) -> &[f32; PHI_BINS + 1] {
        let s = COS_BINS + 1 + r * (PHI_BINS + 1);
        self.cdf[s..s + PHI_BINS + 1].try_into().expect("row CDF")
    }

    /// [`Distribution2D::sample`]'s point.
    #[inline]
    fn sample(&self, u: Vec2) -> Vec2 {
        let (v, row) = sample_continuous(self.marginal(), u.y, self.sorted);
        let (x, _) = sample_continuous(self.row(row), u.x, self.sorted);
        Vec2::new(x, v)
    }

    /// [`Distribution2D::density`].
    #[inline]
    fn density(&self, p: Vec2) -> f32 {
        // `cdf_density`'s cells of p.y and p.x.
        let row = ((p.y * COS_BINS as f32) as usize).min(COS_BINS - 1);
        let col = ((p.x * PHI_BINS as f32) as usize).min(PHI_BINS - 1);
        self.density[row * PHI_BINS + col]
    }
}

/// [`crate::distribution::Distribution1D::sample_continuous`] over a CDF of N = n + 1 values:
/// (x, cell). For a `sorted` CDF (non-decreasing, no NaN) the cell comes from counting the values
/// ≤ u, which is the partition point [`cdf_sample`]'s binary search finds (the predicate holds on
/// a prefix), so the same cell, then the same arithmetic: the same point to the bit. The count is
/// a few independent vector compares where the search was a chain of ~5 dependent loads.
#[inline(always)]
fn sample_continuous<const N: usize>(cdf: &[f32; N], u: f32, sorted: bool) -> (f32, usize) {
    if !sorted {
        let (i, _, rest) = cdf_sample(cdf, u);
        return ((i as f32 + rest) / (N - 1) as f32, i);
    }
    let n = N - 1;
    let below: u32 = cdf.iter().map(|&c| (c <= u) as u32).sum();
    let i = (below as usize).saturating_sub(1).min(n - 1);
    // `cdf_pmf` and `cdf_sample`'s remainder, with i + 1 ≤ n in range.
    let p = cdf[i + 1] - cdf[i];
    let rest = if p > 0.0 {
        ((u - cdf[i]) / p).clamp(0.0, 1.0 - f32::EPSILON)
    } else {
        0.0
    };
    ((i as f32 + rest) / n as f32, i)
}

/// The view whose share of [0, 1) holds `x`: the views of weight > 0 (not ≤ 0) in order, each
/// taking its weight's width, the last of them taking what rounding leaves beyond their sum (the
/// first view when none is used). By selects, not a loop that breaks: where `x` falls is random
/// from one draw to the next, and the break was the sampler's most mispredicted branch. The same
/// subtractions in the same order as that loop, so the same view.
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn pick_view(views: &Weights3, mut x: f32) -> u32 {
    let mut pick = views[0].0;
    let mut done = false;
    for &(v, w) in views {
        let used = !(w <= 0.0) & !done;
        pick = std::hint::select_unpredictable(used, v, pick);
        let stop = used & (x < w);
        // The subtraction is always made, of w · 1 = w or of w · 0: any select of floats, even
        // one on their bits, was compiled to a branch (baseline x86-64 has no float blend).
        // w · 0 = ±0 leaves x as it is (x ≥ 0, never −0) for the finite w ≤ 0 of an unused
        // view; after the stop x is no longer read.
        x -= w * (used & !stop) as u8 as f32;
        done |= stop;
    }
    pick
}

impl BtfSampler {
    /// Builds one table per measured view from the dataset's per-slice mean colours.
    pub fn new(btf: &Btf, means: SliceMeans<'_>) -> BtfSampler {
        let source = btf.source();
        let convention = source.convention();
        let nv = source.views().len();
        let tables = (0..nv)
            .map(|v| {
                let wo = convention.from_dataset(source.views().directions()[v]);
                let mut w = vec![0.0f32; COS_BINS * PHI_BINS];
                for t in 0..COS_BINS {
                    let cos_t = (t as f32 + 0.5) / COS_BINS as f32;
                    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                    for p in 0..PHI_BINS {
                        let phi = (p as f32 + 0.5) / PHI_BINS as f32 * TAU;
                        let wi = Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
                        let value = btf
                            .weights(wi, wo.normalize())
                            .map(|(pairs, n)| {
                                pairs[..n]
                                    .iter()
                                    .map(|&(l, vv, wt)| wt * luminance(means.get(l, vv)).max(0.0))
                                    .sum::<f32>()
                            })
                            .unwrap_or(0.0);
                        w[t * PHI_BINS + p] = value;
                    }
                }
                if w.iter().all(|&x| x <= 0.0) {
                    w.iter_mut().for_each(|x| *x = 1.0);
                }
                ViewTable::new(&Distribution2D::new(&w, PHI_BINS, COS_BINS))
            })
            .collect();
        BtfSampler { tables }
    }

    /// Draws local ω_i for the ω_o whose view interpolation weights are `views`
    /// ([`Btf::view_weights`]); returns it with its solid-angle density.
    pub fn sample(&self, views: &Weights3, u: Vec2, uc: f32) -> Option<(Vec3, f32)> {
        // The density is read at the drawn table point itself (φ/2π, cos θ), not recovered from
        // ω_i through atan2: the same density except on bin edges (a set of measure zero).
        let p = if uc < UNIFORM_FRACTION {
            Vec2::new(u.y, u.x)
        } else {
            // Reuse uc to pick the view: remap the part above the uniform fraction to [0, 1).
            let x = (uc - UNIFORM_FRACTION) / (1.0 - UNIFORM_FRACTION);
            let p = self.tables[pick_view(views, x) as usize].sample(u);
            Vec2::new(p.x, p.y.clamp(0.0, 1.0))
        };
        let cos_t = p.y;
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let (sin_p, cos_p) = (p.x * TAU).sin_cos();
        let wi = Vec3::new(sin_t * cos_p, sin_t * sin_p, cos_t);
        if wi.z <= 0.0 {
            return None;
        }
        let pdf = self.pdf_at(views, Vec2::new(p.x.min(0.999_999), p.y.min(0.999_999)));
        (pdf > 0.0).then_some((wi, pdf))
    }

    /// The mixture density at table point `p` = (φ/2π, cos θ) in [0, 1)².
    #[inline]
    fn pdf_at(&self, views: &Weights3, p: Vec2) -> f32 {
        let table: f32 = views
            .iter()
            .filter(|&&(_, w)| w > 0.0)
            .map(|&(v, w)| w * self.tables[v as usize].density(p))
            .sum::<f32>()
            / TAU;
        UNIFORM_FRACTION / TAU + (1.0 - UNIFORM_FRACTION) * table
    }

    /// The density [`Self::sample`] draws local `wi` with, for view weights `views`.
    pub fn pdf(&self, views: &Weights3, wi: Vec3) -> f32 {
        if wi.z <= 0.0 {
            return 0.0;
        }
        let phi = wi.y.atan2(wi.x).rem_euclid(TAU);
        self.pdf_at(
            views,
            Vec2::new((phi / TAU).min(0.999_999), wi.z.min(0.999_999)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The loop [`pick_view`] replaced, as it was.
    fn pick_view_loop(views: &Weights3, mut x: f32) -> u32 {
        let mut pick = views[0].0;
        for &(v, w) in views {
            if w <= 0.0 {
                continue;
            }
            pick = v;
            if x < w {
                break;
            }
            x -= w;
        }
        pick
    }

    /// A view weight as the interpolators give them (≥ 0, exact zeros and ones common), or a
    /// negative or NaN one that no interpolator gives, which must not change the pick either.
    fn view_weight() -> impl Strategy<Value = f32> {
        prop_oneof![
            Just(0.0f32),
            Just(1.0f32),
            0.0f32..1.0,
            -1.0f32..0.0,
            Just(-0.0f32),
            Just(f32::NAN),
        ]
    }

    proptest! {
        /// The branch-free pick is the loop's, for fresh random weights and points (the point
        /// also on the running sums, where `x < w` ties).
        #[test]
        fn pick_view_matches_the_loop(
            w in [view_weight(), view_weight(), view_weight()],
            x in 0.0f32..1.0,
        ) {
            let views: Weights3 = [(7, w[0]), (11, w[1]), (13, w[2])];
            let ties = [0.0, w[0], w[0] + w[1], w[1], 1.0 - f32::EPSILON / 2.0];
            for x in std::iter::once(x).chain(ties.into_iter().filter(|t| (0.0..1.0).contains(t))) {
                prop_assert_eq!(pick_view(&views, x), pick_view_loop(&views, x), "x = {}", x);
            }
        }
    }

    proptest! {
        /// The flattened table draws the same points and gives the same densities as the
        /// distribution it copies, to the bit, for fresh random weights (zeros included).
        #[test]
        fn flat_table_matches_distribution_2d(
            w in proptest::collection::vec(prop_oneof![Just(0.0f32), 0.0f32..5.0], COS_BINS * PHI_BINS),
            us in proptest::collection::vec((0.0f32..1.0, 0.0f32..1.0), 64),
        ) {
            let d = Distribution2D::new(&w, PHI_BINS, COS_BINS);
            let t = ViewTable::new(&d);
            prop_assert!(t.sorted);
            // Random points, and points on CDF values themselves (ties, where a count and a
            // binary search could part).
            let on_cdf = t.marginal().iter().zip(t.row(COS_BINS / 2).iter().cycle()).map(|(&b, &a)| (a, b));
            for (a, b) in us.iter().copied().chain(on_cdf).filter(|&(a, b)| a < 1.0 && b < 1.0) {
                let u = Vec2::new(a, b);
                let (p, _) = d.sample(u);
                let q = t.sample(u);
                prop_assert_eq!((p.x.to_bits(), p.y.to_bits()), (q.x.to_bits(), q.y.to_bits()));
                prop_assert_eq!(d.density(u).to_bits(), t.density(u).to_bits());
                prop_assert_eq!(d.density(p).to_bits(), t.density(p).to_bits());
            }
        }
    }
}
