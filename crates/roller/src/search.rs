//! Candidate search over tile positions for one tile size: integral images of the wrap
//! continuation errors give every origin's coarse overlap error in O(1), the best few (after
//! non-maximum suppression) get the exact two cyclic cuts.

use rayon::prelude::*;

use crate::FeatureImage;
use crate::toroidal::{ToroidalTile, double_toroidal};

/// Summed-area table over a `w × h` map, `(w+1) × (h+1)` entries.
struct Integral {
    w: usize,
    sums: Vec<f64>,
}

impl Integral {
    fn new(values: &[f64], w: usize, h: usize) -> Integral {
        let mut sums = vec![0.0f64; (w + 1) * (h + 1)];
        for y in 0..h {
            let mut row = 0.0;
            for x in 0..w {
                row += values[y * w + x];
                sums[(y + 1) * (w + 1) + x + 1] = sums[y * (w + 1) + x + 1] + row;
            }
        }
        Integral { w, sums }
    }

    /// Sum over columns `x0..x1`, rows `y0..y1`.
    fn boxsum(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> f64 {
        let s = |x: usize, y: usize| self.sums[y * (self.w + 1) + x];
        s(x1, y1) - s(x0, y1) - s(x1, y0) + s(x0, y0)
    }
}

/// How source regions may lie in the sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Placement {
    /// Regions lie inside the sample and must not overlap each other (a sample that does not
    /// wrap: overlapping regions would repeat the same texels side by side).
    Disjoint,
    /// The sample wraps seamlessly and the features are a wrapped copy
    /// ([`crate::wrap::wrapped`]) of a `width × height` sample: origins lie inside the sample,
    /// regions may reach across its edges, and two regions only need origins at least
    /// `min_separation` apart on the torus (so the sources are not the same texels).
    Torus {
        /// Sample columns.
        width: usize,
        /// Sample rows.
        height: usize,
        /// Least toroidal Chebyshev distance between two sources' origins.
        min_separation: usize,
    },
}

impl Placement {
    /// Whether two regions of side `side` at origins a and b may both serve as sources.
    pub fn apart(&self, a: (usize, usize), b: (usize, usize), side: usize) -> bool {
        match *self {
            Placement::Disjoint => !regions_overlap(a, b, side),
            Placement::Torus {
                width,
                height,
                min_separation,
            } => crate::wrap::torus_distance(a, b, width, height) >= min_separation,
        }
    }

    /// Origins are `0..x_end` × `0..y_end` for regions of side `side` in the features `f`.
    fn origin_end(&self, f: &FeatureImage, side: usize) -> (usize, usize) {
        let (w, h) = (f.width, f.height);
        let (x, y) = (w + 1 - side, h + 1 - side);
        match *self {
            Placement::Disjoint => (x, y),
            Placement::Torus { width, height, .. } => (x.min(width), y.min(height)),
        }
    }
}

/// Coarse score of every admissible origin for tile side `t`, overlap `o`:
/// mean continuation error over the left strip and over the top strip of the region.
/// Returns `(score, x, y)` over the origins `placement` admits, sorted best first (ties by position,
/// so the order is deterministic).
pub fn coarse_candidates_in(
    f: &FeatureImage,
    t: usize,
    o: usize,
    placement: &Placement,
) -> Vec<(f64, usize, usize)> {
    let (w, h) = (f.width, f.height);
    if t + o > w || t + o > h {
        return Vec::new();
    }
    let (x_end, y_end) = placement.origin_end(f, t + o);
    // dw(x, y) = d(F(x, y), F(x + t, y)); dh(x, y) = d(F(x, y), F(x, y + t)).
    let dw: Vec<f64> = (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            (0..w).map(move |x| {
                if x + t < w {
                    f.distance2((x, y), (x + t, y)) as f64
                } else {
                    0.0
                }
            })
        })
        .collect();
    let dh: Vec<f64> = (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            (0..w).map(move |x| {
                if y + t < h {
                    f.distance2((x, y), (x, y + t)) as f64
                } else {
                    0.0
                }
            })
        })
        .collect();
    let (iw, ih) = (Integral::new(&dw, w, h), Integral::new(&dh, w, h));
    let norm = 1.0 / (o * (t + o)) as f64;
    let mut out: Vec<(f64, usize, usize)> = (0..y_end)
        .into_par_iter()
        .flat_map_iter(|r| {
            let (iw, ih) = (&iw, &ih);
            (0..x_end).map(move |s| {
                let ev = iw.boxsum(s, r, s + o, r + t + o);
                let eh = ih.boxsum(s, r, s + t + o, r + o);
                ((ev + eh) * norm, s, r)
            })
        })
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0).then((a.2, a.1).cmp(&(b.2, b.1))));
    out
}

/// Whether the `(t+o)²` regions at a and b overlap.
pub fn regions_overlap(a: (usize, usize), b: (usize, usize), side: usize) -> bool {
    a.0.abs_diff(b.0) < side && a.1.abs_diff(b.1) < side
}

/// Picks up to `keep` origins from the sorted coarse list, each at Chebyshev distance
/// ≥ `spacing` from those already kept (non-maximum suppression).
pub fn suppress(
    sorted: &[(f64, usize, usize)],
    keep: usize,
    spacing: usize,
) -> Vec<(usize, usize)> {
    let mut kept: Vec<(usize, usize)> = Vec::with_capacity(keep);
    for &(_, x, y) in sorted {
        if kept.len() >= keep {
            break;
        }
        if kept
            .iter()
            .all(|&(kx, ky)| kx.abs_diff(x).max(ky.abs_diff(y)) >= spacing)
        {
            kept.push((x, y));
        }
    }
    kept
}

/// The result of searching one tile size.
#[derive(Clone, Debug)]
pub struct SizeResult {
    /// Tile side.
    pub size: usize,
    /// Overlap.
    pub overlap: usize,
    /// `count` tiles from non-overlapping regions, best q first.
    pub tiles: Vec<ToroidalTile>,
    /// Mean q of the chosen tiles.
    pub score: f64,
    /// Every tile evaluated with exact cuts, best q first (the pool for source selection).
    pub pool: Vec<ToroidalTile>,
}

/// Finds `count` double-toroidal tiles of side `t` from sample regions placed as
/// `placement` admits, minimising their cut cost. `None` when the sample cannot host `count`
/// such regions.
pub fn search_size_in(
    f: &FeatureImage,
    t: usize,
    count: usize,
    candidates: usize,
    gbar: f64,
    placement: &Placement,
) -> Option<SizeResult> {
    let o = crate::toroidal::overlap_for(t);
    let sorted = coarse_candidates_in(f, t, o, placement);
    if sorted.is_empty() {
        return None;
    }
    let side = t + o;
    let mut origins = suppress(&sorted, candidates.max(count), (t / 4).max(1));
    let evaluate = |origins: &[(usize, usize)]| evaluate_origins(f, origins, t, o, gbar);
    let pick_disjoint = |tiles: &[ToroidalTile]| pick_apart(tiles, count, placement, side);
    let mut pool = evaluate(&origins);
    let mut chosen = pick_disjoint(&pool);
    if chosen.len() < count {
        // The suppressed list clusters in the best area: add the best coarse origins that are
        // disjoint from each other, which exist whenever the sample can host `count` regions.
        let mut disjoint: Vec<(usize, usize)> = Vec::new();
        for &(_, x, y) in &sorted {
            if disjoint.iter().all(|&d| placement.apart(d, (x, y), side)) {
                disjoint.push((x, y));
                if disjoint.len() == count {
                    break;
                }
            }
        }
        origins.extend(disjoint.iter().copied());
        origins.sort_unstable();
        origins.dedup();
        pool = evaluate(&origins);
        chosen = pick_disjoint(&pool);
        if chosen.len() < count && disjoint.len() == count {
            chosen = evaluate(&disjoint);
        }
        if chosen.len() < count && *placement == Placement::Disjoint {
            // Tight fits: the grid packing always works when `count` regions fit at all.
            let (w, h) = (f.width, f.height);
            let grid: Vec<(usize, usize)> = (0..h / side)
                .flat_map(|j| (0..w / side).map(move |i| (i * side, j * side)))
                .collect();
            if grid.len() >= count {
                chosen = pick_disjoint(&evaluate(&grid));
            }
        }
    }
    if chosen.len() < count {
        return None;
    }
    let score = chosen.iter().map(|t| t.q).sum::<f64>() / count as f64;
    Some(SizeResult {
        size: t,
        overlap: o,
        tiles: chosen,
        score,
        pool,
    })
}

/// Exact double-toroidal tiles at `origins`, best (lowest cut error) first; ties by origin so the
/// order never depends on the thread pool.
pub(crate) fn evaluate_origins(
    f: &FeatureImage,
    origins: &[(usize, usize)],
    t: usize,
    o: usize,
    gbar: f64,
) -> Vec<ToroidalTile> {
    let mut tiles: Vec<ToroidalTile> = origins
        .par_iter()
        .map(|&(x, y)| double_toroidal(f, x, y, t, o, gbar))
        .collect();
    sort_by_quality(&mut tiles);
    tiles
}

/// Best first, ties broken by origin (row-major) for a thread-independent order.
pub(crate) fn sort_by_quality(tiles: &mut [ToroidalTile]) {
    tiles.sort_by(|a, b| {
        a.q.total_cmp(&b.q)
            .then((a.origin_y, a.origin_x).cmp(&(b.origin_y, b.origin_x)))
    });
}

/// Greedy pick of up to `count` tiles from a best-first list, each `placement`-apart from all
/// picked before it (regions of `side` pixels).
pub(crate) fn pick_apart(
    tiles: &[ToroidalTile],
    count: usize,
    placement: &Placement,
    side: usize,
) -> Vec<ToroidalTile> {
    let mut chosen: Vec<ToroidalTile> = Vec::new();
    for tile in tiles {
        if chosen.len() == count {
            break;
        }
        let here = (tile.origin_x, tile.origin_y);
        if chosen
            .iter()
            .all(|c| placement.apart((c.origin_x, c.origin_y), here, side))
        {
            chosen.push(tile.clone());
        }
    }
    chosen
}
