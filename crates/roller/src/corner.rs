//! The complete corner-tile set built from C double-toroidal source tiles.
//!
//! **Why corner tiles rather than edge Wang tiles.** Both give a complete set of 16 tiles for two
//! colours, both are looked up in O(1) by hashing lattice elements, and neither rotates or
//! mirrors anything (which would change BTF azimuths). But edge Wang tiles built from toroidal
//! sources meet four different sources at every tile corner (Cohen's "corner problem": breaks
//! at the corner texels that no seam explains), and need diagonal seams in rotated lattice
//! coordinates. With corner tiles (Lagae & Dutré 2006), the four quadrants around a lattice
//! point all come from that point's source tile, read at the same local coordinates. Because the
//! source is double-toroidal, these four quadrants form one contiguous wrap of it: the tile
//! edges themselves are invisible, except where a cross seam between two sources crosses them.
//! The cross seams are axis-aligned DP cuts shared by every tile with the same colour pair, so a
//! seam continues unbroken from one tile into the next. The study `roller-wang.md` §5.4 found
//! fewer and cheaper seam texels than with edge Wang tiles on the same data.
//!
//! Layout of tile (nw, ne, sw, se), side t, centre hx = hy = t/2 (x < hx is the left half):
//! * a vertical seam `V[a][b]` separates the regions of two horizontally adjacent lattice
//!   points (a left, b right). It runs over the rows ρ(k) = (hy + k) mod t, k = 0..t: from the
//!   centre of the tile above (k = 0) through their shared edge to the centre of the tile
//!   below; the upper tile uses k < t − hy, the lower one the rest. Value v: texels x < v belong
//!   to a. It is pinned to hx at both ends and stays within a band that shrinks toward the
//!   centres, so it never leaves the wedge |dx| ≤ |dy| in which it is read.
//! * a horizontal seam `H[a][c]` likewise separates vertically adjacent points (a top, c
//!   bottom) over the columns (hx + k) mod t; texels y < u belong to a.

use rayon::prelude::*;

use crate::FeatureImage;
use crate::seam::pinned_min_path;

/// Band half-width of a cross seam at step k of t: it must stay strictly inside its wedge
/// (hence the −1) and within `band` of the midline.
pub fn seam_band(t: usize, band: usize) -> Vec<usize> {
    (0..t)
        .map(|k| band.min(k).min(t - 1 - k).saturating_sub(1))
        .collect()
}

/// The minimum-error cross seam between source `a` (left, or top) and source `b` (right, or
/// bottom) of side t: a vertical seam walks the rows (t/2 + k) mod t, a horizontal one the
/// columns. Step cost is Kwatra's: the two sources' mismatch at both texels flanking the cut.
/// Returns `(path, total cost, largest step cost)`.
pub fn cross_seam(
    f: &FeatureImage,
    a: &[u32],
    b: &[u32],
    t: usize,
    bands: &[usize],
    vertical: bool,
) -> (Vec<usize>, f64, f64) {
    let half = t / 2;
    let d = |x: usize, y: usize| -> f64 {
        f.distance2(unpack(a[y * t + x]), unpack(b[y * t + x])) as f64
    };
    let mut cost = vec![0.0f64; t * t];
    for k in 0..t {
        let line = (half + k) % t;
        for pos in half - bands[k]..=half + bands[k] {
            cost[k * t + pos] = if vertical {
                d(pos - 1, line) + d(pos, line)
            } else {
                d(line, pos - 1) + d(line, pos)
            };
        }
    }
    let (path, total) = pinned_min_path(&cost, t, t, half, bands)
        .expect("a band containing the centre always admits the straight path");
    let max_step = path
        .iter()
        .enumerate()
        .map(|(k, &p)| cost[k * t + p])
        .fold(0.0, f64::max);
    (path, total, max_step)
}

/// Which quadrant texel (x, y) of a t×t corner tile takes, given the four seam values that
/// apply to it: `v_top`/`v_bot` for its row in the upper/lower half, `h_left`/`h_right` for its
/// column in the left/right half. Returns `(top, left)`.
#[inline]
pub fn quadrant(
    x: usize,
    y: usize,
    t: usize,
    v: (usize, usize),
    h: (usize, usize),
) -> (bool, bool) {
    let half = t / 2;
    let dx = (2 * x + 1) as i64 - t as i64;
    let dy = (2 * y + 1) as i64 - t as i64;
    if dx.abs() > dy.abs() {
        let left = x < half;
        (y < if left { h.0 } else { h.1 }, left)
    } else {
        let top = y < half;
        (top, x < if top { v.0 } else { v.1 })
    }
}

/// Corner colours of tile `id` in a complete set of C colours:
/// `id = ((nw·C + ne)·C + sw)·C + se`.
#[inline]
pub fn corners_of(id: usize, c: usize) -> [usize; 4] {
    [id / (c * c * c), (id / (c * c)) % c, (id / c) % c, id % c]
}

/// The inverse of [`corners_of`].
#[inline]
pub fn id_of(nw: usize, ne: usize, sw: usize, se: usize, c: usize) -> usize {
    ((nw * c + ne) * c + sw) * c + se
}

/// Cross seams between every ordered pair of sources, and the sources themselves.
#[derive(Clone, Debug)]
pub struct CornerSet {
    /// Tile side.
    pub size: usize,
    /// Number of colours (= source tiles).
    pub colours: usize,
    /// Source maps, `size²` packed sample coordinates each (`x | y << 16`).
    pub sources: Vec<Vec<u32>>,
    /// `v[a·C + b]`: vertical seam between a (left) and b (right), one value per step.
    pub v: Vec<Vec<usize>>,
    /// `h[a·C + c]`: horizontal seam between a (top) and c (bottom).
    pub h: Vec<Vec<usize>>,
    /// Total Kwatra cost of each vertical seam (0 when a = b).
    pub v_cost: Vec<f64>,
    /// Total Kwatra cost of each horizontal seam.
    pub h_cost: Vec<f64>,
    /// Largest single-step cost on any seam.
    pub max_step_cost: f64,
}

fn unpack(p: u32) -> (usize, usize) {
    ((p & 0xffff) as usize, (p >> 16) as usize)
}

impl CornerSet {
    /// Computes the 2·C² cross seams for sources of side `t`, with band half-width `band`.
    pub fn new(f: &FeatureImage, sources: Vec<Vec<u32>>, t: usize, band: usize) -> CornerSet {
        let c = sources.len();
        let bands = seam_band(t, band);
        let src = &sources;
        let solve = |a: usize, b: usize, vertical: bool| -> (Vec<usize>, f64, f64) {
            if a == b {
                return (vec![t / 2; t], 0.0, 0.0);
            }
            cross_seam(f, &src[a], &src[b], t, &bands, vertical)
        };
        let jobs: Vec<(usize, usize, bool)> = (0..c)
            .flat_map(|a| (0..c).flat_map(move |b| [(a, b, true), (a, b, false)]))
            .collect();
        let solved: Vec<(Vec<usize>, f64, f64)> =
            jobs.par_iter().map(|&(a, b, v)| solve(a, b, v)).collect();
        let mut set = CornerSet {
            size: t,
            colours: c,
            sources: Vec::new(),
            v: vec![Vec::new(); c * c],
            h: vec![Vec::new(); c * c],
            v_cost: vec![0.0; c * c],
            h_cost: vec![0.0; c * c],
            max_step_cost: 0.0,
        };
        for (&(a, b, vertical), (path, total, max_step)) in jobs.iter().zip(solved) {
            set.max_step_cost = set.max_step_cost.max(max_step);
            if vertical {
                set.v[a * c + b] = path;
                set.v_cost[a * c + b] = total;
            } else {
                set.h[a * c + b] = path;
                set.h_cost[a * c + b] = total;
            }
        }
        set.sources = sources;
        set
    }

    /// The corner (0 = nw, 1 = ne, 2 = sw, 3 = se) whose source texel (x, y) of tile `id` shows.
    pub fn corner_at(&self, id: usize, x: usize, y: usize) -> usize {
        let (t, c) = (self.size, self.colours);
        let half = t / 2;
        let [nw, ne, sw, se] = corners_of(id, c);
        let v_top = if y < half {
            self.v[nw * c + ne][y + t - half]
        } else {
            0
        };
        let v_bot = if y >= half {
            self.v[sw * c + se][y - half]
        } else {
            0
        };
        let h_left = if x < half {
            self.h[nw * c + sw][x + t - half]
        } else {
            0
        };
        let h_right = if x >= half {
            self.h[ne * c + se][x - half]
        } else {
            0
        };
        match quadrant(x, y, t, (v_top, v_bot), (h_left, h_right)) {
            (true, true) => 0,
            (true, false) => 1,
            (false, true) => 2,
            (false, false) => 3,
        }
    }

    /// The source tile (colour) texel (x, y) of tile `id` reads.
    pub fn source_at(&self, id: usize, x: usize, y: usize) -> usize {
        corners_of(id, self.colours)[self.corner_at(id, x, y)]
    }

    /// Number of tiles of the complete set: C⁴.
    pub fn tile_count(&self) -> usize {
        self.colours.pow(4)
    }

    /// All tile maps, tile-major (`id · t² + y · t + x`), packed sample coordinates.
    pub fn build_maps(&self) -> Vec<u32> {
        let t = self.size;
        let mut maps = vec![0u32; self.tile_count() * t * t];
        maps.par_chunks_mut(t * t)
            .enumerate()
            .for_each(|(id, tile)| {
                for y in 0..t {
                    for x in 0..t {
                        tile[y * t + x] = self.sources[self.source_at(id, x, y)][y * t + x];
                    }
                }
            });
        maps
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A random path over t steps inside `seam_band(t, band)` around t/2 with unit steps.
    fn random_seam(t: usize, band: usize, bits: &[u8]) -> Vec<usize> {
        let bands = seam_band(t, band);
        let half = t as i64 / 2;
        let mut v = half;
        let mut out = Vec::with_capacity(t);
        for k in 0..t {
            let step = bits[k % bits.len()] as i64 % 3 - 1;
            let lim = bands[k] as i64;
            // Also stay reachable: cannot move faster than 1 per step back to the pinned end.
            let cand = (v + step).clamp(half - lim, half + lim);
            v = if (cand - v).abs() <= 1 {
                cand
            } else {
                v + (cand - v).signum()
            };
            out.push(v as usize);
        }
        out
    }

    proptest! {
        /// The labelling reads each seam exactly: a texel is "left" iff it is left of the
        /// vertical seam of its row, and "top" iff it is above the horizontal seam of its
        /// column. So the cuts actually made are the DP paths, whatever their shape in the band.
        #[test]
        fn seams_are_read_exactly(t in 6usize..40, band in 1usize..12, bits in prop::collection::vec(any::<u8>(), 1..64)) {
            let half = t / 2;
            let vt = random_seam(t, band, &bits);
            let vb = random_seam(t, band, &bits.iter().rev().copied().collect::<Vec<_>>());
            let hl = random_seam(t, band, &bits.iter().map(|b| b.wrapping_mul(7)).collect::<Vec<_>>());
            let hr = random_seam(t, band, &bits.iter().map(|b| b.wrapping_add(1)).collect::<Vec<_>>());
            for y in 0..t {
                for x in 0..t {
                    let v = (if y < half { vt[y + t - half] } else { 0 }, if y >= half { vb[y - half] } else { 0 });
                    let h = (if x < half { hl[x + t - half] } else { 0 }, if x >= half { hr[x - half] } else { 0 });
                    let (top, left) = quadrant(x, y, t, v, h);
                    let v_here = if y < half { v.0 } else { v.1 };
                    let h_here = if x < half { h.0 } else { h.1 };
                    prop_assert_eq!(left, x < v_here, "x {} y {} t {}", x, y, t);
                    prop_assert_eq!(top, y < h_here, "x {} y {} t {}", x, y, t);
                }
            }
        }
    }

    fn noise_features(w: usize, h: usize, seed: u64) -> FeatureImage {
        let data = (0..w * h * 2)
            .map(|i| {
                (crate::hash::mix64(seed ^ (i as u64).wrapping_mul(0x9e37)) >> 40) as f32
                    / (1u64 << 24) as f32
            })
            .collect();
        FeatureImage::new(w, h, 2, data).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]

        /// Structural continuity: across every tile edge of a randomly coloured lattice, the
        /// texels on both sides belong to the same lattice point (so they are wrap neighbours
        /// in that point's toroidal source) except at most one pair per edge, where a cross
        /// seam steps over the edge; and that pair is where the seam is.
        #[test]
        fn tile_edges_break_only_where_a_seam_crosses(seed in any::<u64>(), t in 8usize..24, c in 2usize..=3, band in 1usize..8) {
            let o = crate::toroidal::overlap_for(t);
            let side = t + o;
            let f = noise_features(side * c, side, seed);
            let sources: Vec<Vec<u32>> = (0..c)
                .map(|k| {
                    crate::toroidal::double_toroidal(&f, k * side, 0, t, o, 1.0)
                        .map
                        .iter()
                        .map(|&(x, y)| x as u32 | ((y as u32) << 16))
                        .collect()
                })
                .collect();
            let set = CornerSet::new(&f, sources, t, band);
            let n = 5i64;
            let key = crate::hash::seed_key(seed);
            let colour = |i: i64, j: i64| crate::hash::pick(crate::hash::lattice_hash(key, i, j), c as u32) as usize;
            let id_at = |i: i64, j: i64| id_of(colour(i, j), colour(i + 1, j), colour(i, j + 1), colour(i + 1, j + 1), c);
            // Lattice point owning texel (x, y) of tile (i, j).
            let owner = |i: i64, j: i64, x: usize, y: usize| -> (i64, i64) {
                let k = set.corner_at(id_at(i, j), x, y) as i64;
                (i + (k & 1), j + (k >> 1))
            };
            for j in 0..n {
                for i in 0..n {
                    // Right edge of tile (i, j) and top edge of tile (i, j + 1).
                    let right: Vec<usize> = (0..t).filter(|&y| owner(i, j, t - 1, y) != owner(i + 1, j, 0, y)).collect();
                    let below: Vec<usize> = (0..t).filter(|&x| owner(i, j, x, t - 1) != owner(i, j + 1, x, 0)).collect();
                    prop_assert!(right.len() <= 1, "right edge breaks {:?}", right);
                    prop_assert!(below.len() <= 1, "bottom edge breaks {:?}", below);
                    let half = t / 2;
                    if let Some(&y) = right.first() {
                        // The horizontal seam between (i+1, j) and (i+1, j+1) steps at the edge.
                        let h = &set.h[colour(i + 1, j) * c + colour(i + 1, j + 1)];
                        prop_assert!(h[t - half - 1] != h[t - half] && (y == h[t - half - 1].min(h[t - half])));
                    }
                    if let Some(&x) = below.first() {
                        let v = &set.v[colour(i, j + 1) * c + colour(i + 1, j + 1)];
                        prop_assert!(v[t - half - 1] != v[t - half] && (x == v[t - half - 1].min(v[t - half])));
                    }
                }
            }
        }
    }

    #[test]
    fn ids_and_corners_are_inverse() {
        for c in 1..=4 {
            for id in 0..c * c * c * c {
                let [a, b, d, e] = corners_of(id, c);
                assert_eq!(id_of(a, b, d, e, c), id);
            }
        }
    }
}
