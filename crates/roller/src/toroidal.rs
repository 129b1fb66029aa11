//! Double-toroidal tiles: a sample region made to wrap onto itself in both directions by two
//! cyclic minimum-error boundary cuts (the core of the BTF Roller).
//!
//! The region is `(t + o) × (t + o)` texels at origin (column `s`, row `r`); `o` is the overlap.
//! 1. Vertical cut: a copy of the tile placed to the right of itself would continue the
//!    previous copy naturally with columns `t..t+o` of the region. In each row the cut decides
//!    where that continuation gives way to the tile's own columns `0..o`. The cut is a closed loop
//!    of period t, so the rows `t..t+o` of the strip reuse the cut of rows `0..o` (their costs
//!    are added in) and the strip wraps vertically with the same cut.
//! 2. Horizontal cut: the same on the resulting t-periodic strip, rows `t..t+o` against `0..o`,
//!    a closed loop of period t over the columns.
//!
//! The result is a coordinate map tile texel → sample texel. Every sample neighbour relation is
//! kept except across the two cuts, whose cost the DP minimised.

use crate::FeatureImage;
use crate::seam::cyclic_min_path;

/// One double-toroidal tile.
#[derive(Clone, Debug, PartialEq)]
pub struct ToroidalTile {
    /// Tile side t.
    pub size: usize,
    /// Region origin: column.
    pub origin_x: usize,
    /// Region origin: row.
    pub origin_y: usize,
    /// `size²` sample coordinates `(sx, sy)`, row-major over the tile.
    pub map: Vec<(u16, u16)>,
    /// Vertical (left/right wrap) cut: column in `0..o` per tile row.
    pub cut_x: Vec<usize>,
    /// Horizontal (top/bottom wrap) cut: row in `0..o` per tile column.
    pub cut_y: Vec<usize>,
    /// Total feature cost of the vertical cut.
    pub cost_v: f64,
    /// Total feature cost of the horizontal cut.
    pub cost_h: f64,
    /// Largest single-texel cost on either cut.
    pub max_texel_cost: f64,
    /// Normalised cut cost q = (cost_v/t + cost_h/t) / (2 ḡ): about 1 means seams cost what
    /// natural neighbour steps cost.
    pub q: f64,
}

/// Overlap used for tile size t (Efros & Freeman: a sixth of the block), kept below t/2.
pub fn overlap_for(t: usize) -> usize {
    let o = ((t as f64) / 6.0).round() as usize;
    o.max(4).min(t.saturating_sub(1) / 2).max(1)
}

/// Builds the double-toroidal tile of side `t` with overlap `o` from the region at (s, r)
/// (column, row). The region `(t+o)²` must lie inside the sample. `gbar` is the natural
/// neighbour difference used to normalise q.
pub fn double_toroidal(
    f: &FeatureImage,
    s: usize,
    r: usize,
    t: usize,
    o: usize,
    gbar: f64,
) -> ToroidalTile {
    debug_assert!(s + t + o <= f.width && r + t + o <= f.height && o >= 1 && o < t);
    let d = |a: (usize, usize), b: (usize, usize)| f.distance2(a, b) as f64;
    // (1) Vertical cut over rows (cyclic, period t). Cut at column j of row i: the jump is
    // between the continuation R(i, t+j−1) and the tile's own R(i, j), whose natural left
    // neighbour would have been R(i, t+j): cost d(R(i, j), R(i, t+j)).
    let mut cv = vec![0.0f64; t * o];
    for i in 0..t {
        for j in 0..o {
            let mut c = d((s + j, r + i), (s + t + j, r + i));
            if i < o {
                c += d((s + j, r + t + i), (s + t + j, r + t + i));
            }
            cv[i * o + j] = c;
        }
    }
    let (cut_x, cost_v) = cyclic_min_path(&cv, t, o);
    // Strip (t+o) rows × t columns, as sample coordinates (x, y).
    let strip = |i: usize, j: usize| -> (usize, usize) {
        if j < cut_x[i % t] {
            (s + t + j, r + i)
        } else {
            (s + j, r + i)
        }
    };
    // (2) Horizontal cut over columns (cyclic, period t), on the strip.
    let mut ch = vec![0.0f64; t * o];
    for j in 0..t {
        for i in 0..o {
            ch[j * o + i] = d(strip(i, j), strip(t + i, j));
        }
    }
    let (cut_y, cost_h) = cyclic_min_path(&ch, t, o);
    let mut map = Vec::with_capacity(t * t);
    for i in 0..t {
        for j in 0..t {
            let (x, y) = if i < cut_y[j] {
                strip(t + i, j)
            } else {
                strip(i, j)
            };
            map.push((x as u16, y as u16));
        }
    }
    let mut max_texel_cost = 0.0f64;
    for (i, &j) in cut_x.iter().enumerate() {
        max_texel_cost = max_texel_cost.max(cv[i * o + j]);
    }
    for (j, &i) in cut_y.iter().enumerate() {
        max_texel_cost = max_texel_cost.max(ch[j * o + i]);
    }
    let q = (cost_v / t as f64 + cost_h / t as f64) / (2.0 * gbar.max(1e-30));
    ToroidalTile {
        size: t,
        origin_x: s,
        origin_y: r,
        map,
        cut_x,
        cut_y,
        cost_v,
        cost_h,
        max_texel_cost,
        q,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn random_features(w: usize, h: usize, c: usize, seed: u64) -> FeatureImage {
        let data = (0..w * h * c)
            .map(|i| {
                (crate::hash::mix64(seed ^ (i as u64 * 0x9e37)) >> 40) as f32 / (1u64 << 24) as f32
            })
            .collect();
        FeatureImage::new(w, h, c, data).unwrap()
    }

    proptest! {
        /// In the tile repeated periodically, a 4-neighbour pair whose sources are not sample
        /// neighbours must lie on a cut: per row at most one break from the vertical cut plus
        /// the steps of the horizontal cut, per column at most one plus the vertical cut's steps
        /// (summed over the tile: t + steps).
        #[test]
        fn breaks_lie_on_the_two_cuts(seed in any::<u64>(), t in 8usize..20) {
            let o = overlap_for(t);
            let f = random_features(t + o + 3, t + o + 2, 2, seed);
            let tile = double_toroidal(&f, 2, 1, t, o, 1.0);
            let at = |x: usize, y: usize| tile.map[(y % t) * t + (x % t)];
            let steps = |cut: &[usize]| -> usize {
                (0..t).map(|k| cut[k].abs_diff(cut[(k + 1) % t])).sum()
            };
            let (sv, sh) = (steps(&tile.cut_x), steps(&tile.cut_y));
            let mut row_breaks = 0;
            let mut col_breaks = 0;
            for y in 0..t {
                for x in 0..t {
                    let (a, b, c) = (at(x, y), at(x + 1, y), at(x, y + 1));
                    if (b.0 as i64 - a.0 as i64, b.1 as i64 - a.1 as i64) != (1, 0) { row_breaks += 1; }
                    if (c.0 as i64 - a.0 as i64, c.1 as i64 - a.1 as i64) != (0, 1) { col_breaks += 1; }
                }
            }
            prop_assert!(row_breaks <= t + sh, "row breaks {row_breaks} > {t} + {sh}");
            prop_assert!(col_breaks <= t + sv, "col breaks {col_breaks} > {t} + {sv}");
            // Every source lies inside the region.
            for &(x, y) in &tile.map {
                prop_assert!((2..2 + t + o).contains(&(x as usize)) && (1..1 + t + o).contains(&(y as usize)));
            }
        }
    }

    #[test]
    fn exactly_periodic_region_costs_nothing_and_reproduces_the_input() {
        let p = 6;
        let cell = random_features(p, p, 3, 11);
        let (w, h) = (40, 40);
        let mut data = Vec::new();
        for y in 0..h {
            for x in 0..w {
                data.extend_from_slice(cell.texel(x % p, y % p));
            }
        }
        let f = FeatureImage::new(w, h, 3, data).unwrap();
        let t = 3 * p;
        let o = overlap_for(t);
        let tile = double_toroidal(&f, 5, 7, t, o, f.neighbour_difference() as f64);
        assert_eq!(tile.q, 0.0);
        assert_eq!(tile.cost_v + tile.cost_h, 0.0);
        // The tile repeated periodically reproduces the periodic input, up to a translation.
        let (x0, y0) = tile.map[0];
        for y in 0..2 * t {
            for x in 0..2 * t {
                let (sx, sy) = tile.map[(y % t) * t + x % t];
                assert_eq!(
                    f.texel(sx as usize, sy as usize),
                    f.texel((x0 as usize + x) % p, (y0 as usize + y) % p)
                );
            }
        }
    }
}
