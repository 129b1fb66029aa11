//! Choosing the C source tiles of a corner set so that they suit each other.
//!
//! Any two sources meet along cross seams, so the best set is not simply the C tiles of least
//! wrap cost: a tile whose content cannot be joined to the others makes every seam between
//! them visible. The objective is the mean wrap cost q of the chosen tiles plus the mean cost
//! of the cross seams between every pair (both orders, both directions), normalised alike. The
//! best disjoint pair is found exhaustively, then tiles are added greedily.
//!
//! For periodic samples the pool also holds copies of the best tile shifted by whole periods
//! (each refined by ±2 texels to follow a period that is not a whole number of texels): they
//! show the same weave at the same phase, so cross seams between them only have to hide the
//! irregularities, which is what the enlargement should vary.

use rayon::prelude::*;

use crate::FeatureImage;
use crate::corner::{cross_seam, seam_band};
use crate::search::{Placement, evaluate_origins};
use crate::toroidal::ToroidalTile;

/// Candidates kept from each source (best wrap cost and period shifts).
const POOL_PER_KIND: usize = 16;

fn packed(tile: &ToroidalTile) -> Vec<u32> {
    tile.map
        .iter()
        .map(|&(x, y)| x as u32 | ((y as u32) << 16))
        .collect()
}

/// Origins of the best tile shifted by whole periods, each nudged by up to ±2 texels to where
/// its region matches the best one's most closely.
fn period_shifts(
    f: &FeatureImage,
    best: &ToroidalTile,
    step: usize,
    side: usize,
    placement: &Placement,
) -> Vec<(usize, usize)> {
    let (w, h) = (f.width, f.height);
    let (bx, by) = (best.origin_x as i64, best.origin_y as i64);
    let (st, sd) = (step as i64, side as i64);
    let mut starts = Vec::new();
    for a in -(w as i64 / st)..=(w as i64 / st) {
        for b in -(h as i64 / st)..=(h as i64 / st) {
            if (a, b) != (0, 0) {
                starts.push((bx + a * st, by + b * st));
            }
        }
    }
    let mismatch = |x: i64, y: i64| -> Option<f64> {
        if x < 0 || y < 0 || x + sd > w as i64 || y + sd > h as i64 {
            return None;
        }
        let mut s = 0.0f64;
        for j in (0..side).step_by(2) {
            for i in (0..side).step_by(2) {
                s += f.distance2(
                    (bx as usize + i, by as usize + j),
                    (x as usize + i, y as usize + j),
                ) as f64;
            }
        }
        Some(s)
    };
    let mut out: Vec<(usize, usize)> = starts
        .par_iter()
        .filter_map(|&(x0, y0)| {
            let mut best: Option<(f64, i64, i64)> = None;
            for dy in -2..=2 {
                for dx in -2..=2 {
                    if let Some(m) = mismatch(x0 + dx, y0 + dy)
                        && best.is_none_or(|b| m < b.0)
                    {
                        best = Some((m, x0 + dx, y0 + dy));
                    }
                }
            }
            best.map(|(_, x, y)| match *placement {
                // The wrapped copy repeats the sample: the same region starts inside it.
                Placement::Torus { width, height, .. } => (x as usize % width, y as usize % height),
                Placement::Disjoint => (x as usize, y as usize),
            })
        })
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Picks `count` tiles from `pool` (best q first), pairwise apart as `placement` requires, that
/// minimise mean wrap cost plus mean cross-seam cost. `step` > 1 is the sample's period.
/// Returns `None` when no such set of that size exists in the pool.
// Each argument is an independent analysis quantity; a struct would only rename them.
#[allow(clippy::too_many_arguments)]
pub fn select_sources(
    f: &FeatureImage,
    pool: &[ToroidalTile],
    count: usize,
    step: usize,
    overlap: usize,
    band: usize,
    gbar: f64,
    placement: &Placement,
) -> Option<Vec<ToroidalTile>> {
    let first = pool.first()?;
    let t = first.size;
    let side = t + overlap;
    let mut cands: Vec<ToroidalTile> = pool.iter().take(POOL_PER_KIND).cloned().collect();
    if step > 1 {
        let shifts = period_shifts(f, first, step, side, placement);
        let shifted = evaluate_origins(f, &shifts, t, overlap, gbar);
        cands.extend(shifted.into_iter().take(POOL_PER_KIND));
    }
    let mut seen = std::collections::HashSet::new();
    cands.retain(|c| seen.insert((c.origin_x, c.origin_y)));
    let n = cands.len();
    if n < count {
        return None;
    }
    if count == 1 {
        return Some(vec![cands[0].clone()]);
    }
    let maps: Vec<Vec<u32>> = cands.iter().map(packed).collect();
    let bands = seam_band(t, band);
    let norm = 1.0 / (4.0 * 2.0 * t as f64 * gbar.max(1e-30));
    let disjoint = |a: usize, b: usize| {
        placement.apart(
            (cands[a].origin_x, cands[a].origin_y),
            (cands[b].origin_x, cands[b].origin_y),
            side,
        )
    };
    let pairs: Vec<(usize, usize)> = (0..n)
        .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
        .filter(|&(a, b)| disjoint(a, b))
        .collect();
    let costs: Vec<f64> = pairs
        .par_iter()
        .map(|&(a, b)| {
            let s = |x: usize, y: usize, v: bool| cross_seam(f, &maps[x], &maps[y], t, &bands, v).1;
            (s(a, b, true) + s(b, a, true) + s(a, b, false) + s(b, a, false)) * norm
        })
        .collect();
    let mut pair_cost = vec![f64::INFINITY; n * n];
    for (&(a, b), &c) in pairs.iter().zip(&costs) {
        pair_cost[a * n + b] = c;
        pair_cost[b * n + a] = c;
    }
    let objective = |set: &[usize]| -> f64 {
        let q = set.iter().map(|&i| cands[i].q).sum::<f64>() / set.len() as f64;
        let mut s = 0.0;
        let mut k = 0usize;
        for (i, &a) in set.iter().enumerate() {
            for &b in &set[i + 1..] {
                s += pair_cost[a * n + b];
                k += 1;
            }
        }
        q + s / k.max(1) as f64
    };
    let mut chosen: Vec<usize> = pairs
        .iter()
        .map(|&(a, b)| (objective(&[a, b]), a, b))
        .min_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))))
        .map(|(_, a, b)| vec![a, b])?;
    while chosen.len() < count {
        let next = (0..n)
            .filter(|i| !chosen.contains(i) && chosen.iter().all(|&c| disjoint(c, *i)))
            .map(|i| {
                let mut trial = chosen.clone();
                trial.push(i);
                (objective(&trial), i)
            })
            .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))?;
        chosen.push(next.1);
    }
    // Best wrap cost first, so colour 0 is the best tile.
    chosen.sort_by(|&a, &b| cands[a].q.total_cmp(&cands[b].q).then(a.cmp(&b)));
    Some(chosen.into_iter().map(|i| cands[i].clone()).collect())
}
