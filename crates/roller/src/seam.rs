//! Minimum-error boundary cuts by dynamic programming (Efros & Freeman's quilting recurrence),
//! in the two forms the Roller needs.
//!
//! A path picks one position `x[k] ∈ 0..m` per step `k ∈ 0..n` with `|x[k+1] − x[k]| ≤ 1`, and
//! costs `Σ cost[k·m + x[k]]`. The *cyclic* form also requires `|x[0] − x[n−1]| ≤ 1`, so the
//! path closes on itself: that is what makes a tile wrap seamlessly onto its own copy. The
//! *pinned* form restricts step k to a band around a centre position, which keeps corner-tile
//! seams inside their quadrant and fixes their ends.

/// The closed path of minimal total cost over the `n × m` row-major grid `cost`.
///
/// Exact: the start position is fixed in turn to each of the `m` values, a forward DP runs for
/// each, and only end positions within 1 of the start may close the loop. O(n·m²).
/// Ties go to the smaller start and end positions, so the result is deterministic.
/// Returns `(path, cost)`; an empty grid gives an empty path of cost 0.
pub fn cyclic_min_path(cost: &[f64], n: usize, m: usize) -> (Vec<usize>, f64) {
    assert_eq!(cost.len(), n * m, "cyclic_min_path: cost is not n×m");
    if n == 0 || m == 0 {
        return (Vec::new(), 0.0);
    }
    let mut best_cost = f64::INFINITY;
    let mut best_path = vec![0usize; n];
    let mut acc = vec![f64::INFINITY; m];
    let mut next = vec![f64::INFINITY; m];
    let mut back = vec![0u16; n * m];
    for start in 0..m {
        acc.fill(f64::INFINITY);
        acc[start] = cost[start];
        // Positions farther than k from the start cannot be reached at step k.
        for k in 1..n {
            let lo = start.saturating_sub(k);
            let hi = (start + k).min(m - 1);
            next.fill(f64::INFINITY);
            relax(
                &acc,
                &mut next,
                &cost[k * m..(k + 1) * m],
                &mut back[k * m..(k + 1) * m],
                lo,
                hi,
            );
            std::mem::swap(&mut acc, &mut next);
        }
        let lo = start.saturating_sub(1);
        let hi = (start + 1).min(m - 1);
        for end in lo..=hi {
            if acc[end] < best_cost {
                best_cost = acc[end];
                let mut j = end;
                for k in (0..n).rev() {
                    best_path[k] = j;
                    if k > 0 {
                        j = back[k * m + j] as usize;
                    }
                }
            }
        }
    }
    (best_path, best_cost)
}

/// The open path of minimal cost over `n` steps where step k may only use positions
/// `centre − band[k] ..= centre + band[k]` (positions index `cost[k·m + x]`, `0..m`).
/// With `band[0] = band[n−1] = 0` both ends are pinned to `centre`.
/// Returns `(path, cost)`; `None` when the bands leave no admissible path.
pub fn pinned_min_path(
    cost: &[f64],
    n: usize,
    m: usize,
    centre: usize,
    band: &[usize],
) -> Option<(Vec<usize>, f64)> {
    assert_eq!(cost.len(), n * m, "pinned_min_path: cost is not n×m");
    assert_eq!(band.len(), n, "pinned_min_path: one band width per step");
    if n == 0 {
        return Some((Vec::new(), 0.0));
    }
    let range = |k: usize| {
        let lo = centre.saturating_sub(band[k]);
        let hi = (centre + band[k]).min(m.saturating_sub(1));
        (lo, hi)
    };
    let mut acc = vec![f64::INFINITY; m];
    let mut next = vec![f64::INFINITY; m];
    let mut back = vec![0u16; n * m];
    let (lo, hi) = range(0);
    acc[lo..=hi].copy_from_slice(&cost[lo..=hi]);
    for k in 1..n {
        next.fill(f64::INFINITY);
        let (lo, hi) = range(k);
        relax(
            &acc,
            &mut next,
            &cost[k * m..(k + 1) * m],
            &mut back[k * m..(k + 1) * m],
            lo,
            hi,
        );
        std::mem::swap(&mut acc, &mut next);
    }
    let (lo, hi) = range(n - 1);
    let mut end = None;
    for j in lo..=hi {
        if acc[j].is_finite() && end.is_none_or(|e: usize| acc[j] < acc[e]) {
            end = Some(j);
        }
    }
    let end = end?;
    let total = acc[end];
    let mut path = vec![0usize; n];
    let mut j = end;
    for k in (0..n).rev() {
        path[k] = j;
        if k > 0 {
            j = back[k * m + j] as usize;
        }
    }
    Some((path, total))
}

/// One dynamic-programming step of a seam that moves at most one position per step: position `j`
/// of the new row continues the cheapest of `j − 1, j, j + 1` in the old row (ties go left, then
/// straight, so equal-cost seams are chosen the same way everywhere).
#[inline]
fn relax(acc: &[f64], next: &mut [f64], cost: &[f64], back: &mut [u16], lo: usize, hi: usize) {
    let m = acc.len();
    for j in lo..=hi {
        let mut bj = j;
        let mut bv = acc[j];
        if j > 0 && acc[j - 1] <= bv {
            bv = acc[j - 1];
            bj = j - 1;
        }
        if j + 1 < m && acc[j + 1] < bv {
            bv = acc[j + 1];
            bj = j + 1;
        }
        next[j] = bv + cost[j];
        back[j] = bj as u16;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Every path of the n×m grid, enumerated in base m.
    fn brute_force(
        cost: &[f64],
        n: usize,
        m: usize,
        cyclic: bool,
        allowed: &dyn Fn(usize, usize) -> bool,
    ) -> Option<f64> {
        let mut best: Option<f64> = None;
        let total = m.pow(n as u32);
        for code in 0..total {
            let path: Vec<usize> = (0..n).map(|k| (code / m.pow(k as u32)) % m).collect();
            let steps_ok = path.windows(2).all(|w| w[0].abs_diff(w[1]) <= 1);
            let closed = !cyclic || path[0].abs_diff(path[n - 1]) <= 1;
            let inside = path.iter().enumerate().all(|(k, &x)| allowed(k, x));
            if steps_ok && closed && inside {
                let c: f64 = path.iter().enumerate().map(|(k, &x)| cost[k * m + x]).sum();
                best = Some(best.map_or(c, |b: f64| b.min(c)));
            }
        }
        best
    }

    fn grid() -> impl Strategy<Value = (usize, usize, Vec<f64>)> {
        (1usize..=6, 1usize..=4)
            .prop_flat_map(|(n, m)| (Just(n), Just(m), prop::collection::vec(0.0f64..10.0, n * m)))
    }

    proptest! {
        #[test]
        fn cyclic_dp_equals_brute_force((n, m, cost) in grid()) {
            let (path, c) = cyclic_min_path(&cost, n, m);
            let expected = brute_force(&cost, n, m, true, &|_, _| true).expect("a constant path always exists");
            prop_assert!((c - expected).abs() <= 1e-9 * (1.0 + expected), "dp {c} brute {expected}");
            // The path itself is admissible, closed and costs what was reported.
            prop_assert_eq!(path.len(), n);
            prop_assert!(path.windows(2).all(|w| w[0].abs_diff(w[1]) <= 1));
            prop_assert!(path[0].abs_diff(path[n - 1]) <= 1);
            let recomputed: f64 = path.iter().enumerate().map(|(k, &x)| cost[k * m + x]).sum();
            prop_assert!((recomputed - c).abs() <= 1e-9 * (1.0 + c));
        }

        #[test]
        fn pinned_dp_equals_brute_force((n, m, cost) in grid(), centre_pick in 0usize..4, bands in prop::collection::vec(0usize..3, 6)) {
            let centre = centre_pick % m;
            let mut band: Vec<usize> = bands[..n].to_vec();
            band[0] = 0;
            band[n - 1] = 0;
            let allowed = |k: usize, x: usize| x.abs_diff(centre) <= band[k];
            let expected = brute_force(&cost, n, m, false, &allowed);
            match pinned_min_path(&cost, n, m, centre, &band) {
                Some((path, c)) => {
                    let e = expected.expect("brute force found no path but the DP did");
                    prop_assert!((c - e).abs() <= 1e-9 * (1.0 + e));
                    prop_assert!(path.iter().enumerate().all(|(k, &x)| allowed(k, x)));
                    prop_assert!(path.windows(2).all(|w| w[0].abs_diff(w[1]) <= 1));
                }
                None => prop_assert!(expected.is_none()),
            }
        }
    }

    #[test]
    fn closure_constraint_binds() {
        // The open optimum would go 0 → 2 (cost 0); the loop must come back within 1 of start.
        let m = 3;
        let cost = vec![
            0.0, 5.0, 5.0, //
            5.0, 0.0, 5.0, //
            5.0, 5.0, 0.0, //
        ];
        let (path, c) = cyclic_min_path(&cost, 3, m);
        assert!(path[0].abs_diff(path[2]) <= 1, "{path:?}");
        assert_eq!(c, 5.0);
    }
}
