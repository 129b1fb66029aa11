//! BTF consistency beyond the analysis slices: seams chosen on the features of some slices
//! stay as inconspicuous in slices that were left out of the analysis.

mod common;

use roller::{AnalysisParams, FeatureImage, analyze};

/// Seam visibility ratio of one slice through the tile set: the mean squared RGB step across
/// output 4-neighbour pairs whose sources are not sample neighbours, over the slice's own mean
/// squared neighbour step in the sample. 1 means seams look like natural texture gradients.
fn svr(
    slice: &[[f32; 3]],
    w: usize,
    h: usize,
    lookup: &dyn Fn(i64, i64) -> (u32, u32),
    span: i64,
) -> f64 {
    let d = |a: (u32, u32), b: (u32, u32)| -> f64 {
        let (p, q) = (
            slice[a.1 as usize * w + a.0 as usize],
            slice[b.1 as usize * w + b.0 as usize],
        );
        (0..3).map(|c| ((p[c] - q[c]) as f64).powi(2)).sum()
    };
    let mut natural = (0.0, 0usize);
    for y in 0..h as u32 - 1 {
        for x in 0..w as u32 - 1 {
            natural.0 += d((x, y), (x + 1, y)) + d((x, y), (x, y + 1));
            natural.1 += 2;
        }
    }
    let mut seams = (0.0, 0usize);
    for y in -span..span {
        for x in -span..span {
            let p = lookup(x, y);
            for (q, step) in [(lookup(x + 1, y), (1i64, 0i64)), (lookup(x, y + 1), (0, 1))] {
                if (q.0 as i64 - p.0 as i64, q.1 as i64 - p.1 as i64) != step {
                    seams.0 += d(p, q);
                    seams.1 += 1;
                }
            }
        }
    }
    (seams.0 / seams.1.max(1) as f64) / (natural.0 / natural.1 as f64)
}

#[test]
fn seams_stay_inconspicuous_in_held_out_slices() {
    let (w, h) = (96, 96);
    let slices = common::shaded_slices(w, h, 12, 21);
    let (analysis, held_out): (Vec<_>, Vec<_>) = slices
        .iter()
        .cloned()
        .enumerate()
        .partition(|(k, _)| k % 2 == 0);
    let analysis: Vec<Vec<[f32; 3]>> = analysis.into_iter().map(|(_, s)| s).collect();
    let held_out: Vec<Vec<[f32; 3]>> = held_out.into_iter().map(|(_, s)| s).collect();
    let f = FeatureImage::from_slices(w, h, &analysis, 8).unwrap();
    let set = analyze(&f, &AnalysisParams::default()).unwrap();
    let span = 4 * set.tile_width() as i64;
    let lookup = |x: i64, y: i64| set.lookup(x, y);
    let mean = |v: &[Vec<[f32; 3]>]| {
        v.iter().map(|s| svr(s, w, h, &lookup, span)).sum::<f64>() / v.len() as f64
    };
    let (seen, unseen) = (mean(&analysis), mean(&held_out));
    assert!(
        unseen <= 1.5 * seen,
        "held-out SVR {unseen} vs analysis {seen}"
    );
    // And beat plain repetition of the sample, and (narrowly: on a periodic sample a crop of a
    // whole number of periods is nearly toroidal already) plain crops at the same origins.
    let identity = roller::TileSet::identity(w as u32, h as u32);
    let repeat = |x: i64, y: i64| identity.lookup(x, y);
    let repeated = held_out
        .iter()
        .map(|s| svr(s, w, h, &repeat, span))
        .sum::<f64>()
        / held_out.len() as f64;
    assert!(
        2.0 * unseen < repeated,
        "held-out SVR {unseen} vs plain repetition {repeated}"
    );
    let t = set.tile_width() as i64;
    let o = set.report().source_origins.clone();
    let crops = |x: i64, y: i64| -> (u32, u32) {
        let k = set.corner_colour(x.div_euclid(t), y.div_euclid(t)) as usize;
        (
            o[k][0] + x.rem_euclid(t) as u32,
            o[k][1] + y.rem_euclid(t) as u32,
        )
    };
    let naive = held_out
        .iter()
        .map(|s| svr(s, w, h, &crops, span))
        .sum::<f64>()
        / held_out.len() as f64;
    assert!(
        unseen < naive,
        "held-out SVR {unseen} vs plain crops {naive}"
    );
    eprintln!(
        "SVR analysis {seen:.2}, held out {unseen:.2}, plain crops {naive:.2}, repetition {repeated:.2}"
    );
}
