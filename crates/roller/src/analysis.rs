//! The Roller analysis: from a feature image to a complete tile set.
//!
//! 1. Natural neighbour difference ḡ and minimal tile size from the autocorrelation
//!    ([`crate::autocorr`]); the upper bound from the control field (the whole sample) and the
//!    number of tiles wanted.
//! 2. For each candidate size, by increasing size: coarse scores of every origin
//!    ([`crate::search`]), exact double-toroidal cuts for the best few, the best `tiles`
//!    tiles from pairwise disjoint regions. The first size whose mean normalised cut cost q is
//!    at most `max_seam_ratio` wins (smaller tiles give more variety from one sample);
//!    otherwise the size of least q. Periodic samples only try multiples of the period (and
//!    ±2 texels around them, for periods that are not whole texels).
//! 3. The complete corner-tile set from those sources ([`crate::corner`]).

use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::corner::CornerSet;
use crate::search::{Placement, SizeResult, search_size_in};
use crate::toroidal::overlap_for;
use crate::{FeatureImage, MAX_TILES, MIN_TILE_SIZE, RollerError, TileSet};

/// Parameters of [`analyze`]. `Default` gives 2 tiles, detected size, seed 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnalysisParams {
    /// Number of distinct double-toroidal source tiles = corner colours C (`--btf-tiles`);
    /// the set holds C⁴ tiles. 0 = no synthesis ([`TileSet::identity`]); 1 = one toroidal tile
    /// repeated periodically. At most 6.
    pub tiles: u32,
    /// Tile side in texels (`--btf-tile-size`); 0 = detect.
    pub tile_size: u32,
    /// Seed of the corner hash (and so of the tiling); the analysis itself is deterministic.
    pub seed: u64,
    /// Accept the smallest size whose mean normalised cut cost q is at most this.
    pub max_seam_ratio: f64,
    /// Half-width of the band the cross seams may wander in; 0 = a quarter of the tile.
    pub seam_band: u32,
    /// Origins per size that get the exact cuts (after non-maximum suppression).
    pub candidates: u32,
}

impl Default for AnalysisParams {
    fn default() -> Self {
        AnalysisParams {
            tiles: 2,
            tile_size: 0,
            seed: 0,
            max_seam_ratio: 1.0,
            seam_band: 0,
            candidates: 24,
        }
    }
}

/// Wall-clock time of the analysis phases, in seconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AnalysisTiming {
    /// Neighbour difference and autocorrelation.
    pub bounds_s: f64,
    /// Candidate search and toroidal cuts over all sizes tried.
    pub search_s: f64,
    /// Cross seams and tile maps.
    pub tiles_s: f64,
    /// Everything.
    pub total_s: f64,
}

/// What the analysis found: printed by `btf-trace roll`, stored with the tile set.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AnalysisReport {
    /// Chosen tile side in texels.
    pub tile_size: u32,
    /// Overlap used for the toroidal cuts.
    pub overlap: u32,
    /// Number of distinct toroidal source tiles (corner colours).
    pub source_tiles: u32,
    /// Mean normalised cut cost q of the source tiles (0 = perfect wrap; about 1 = the seams
    /// cost what a natural neighbour step costs).
    pub seam_cost: f64,
    /// q of each source tile.
    pub source_costs: Vec<f64>,
    /// Sample origin (x, y) of each source tile's region.
    pub source_origins: Vec<[u32; 2]>,
    /// Mean cost per step of the cross seams between different sources, normalised like q.
    pub corner_seam_cost: f64,
    /// Largest single-step cost on any cut (toroidal or cross), in squared feature units.
    pub max_seam_step_cost: f64,
    /// Natural neighbour difference ḡ of the sample, squared feature units.
    pub neighbour_difference: f64,
    /// Detected period along x and y, texels.
    pub period: [Option<u32>; 2],
    /// Correlation length along x and y, texels.
    pub correlation_length: [f32; 2],
    /// Tile sizes the search was allowed to try, inclusive.
    pub size_range: [u32; 2],
    /// Number of sizes actually searched.
    pub sizes_tried: u32,
    /// Whether the sample wraps seamlessly and was read on the torus (source regions may
    /// cross its edges, tiles may be as large as the sample).
    #[serde(default)]
    pub toroidal: bool,
    /// Tile sizes were multiples of this (the exact common period; 1 = any size).
    #[serde(default)]
    pub size_step: u32,
    /// Wall-clock times.
    pub timing: AnalysisTiming,
}

/// Largest tile side whose `(t + o)²` regions fit `count` times, disjoint, into a `w × h`
/// sample (as a grid packing, which the search can always fall back to).
pub fn max_tile_size(w: usize, h: usize, count: usize) -> usize {
    let mut best = 0;
    for t in MIN_TILE_SIZE..=w.min(h) {
        let side = t + overlap_for(t);
        if (w / side) * (h / side) >= count.max(1) {
            best = t;
        }
    }
    best
}

/// Runs the Roller analysis on `features` (the control field) and builds the tile set.
pub fn analyze(features: &FeatureImage, params: &AnalysisParams) -> Result<TileSet, RollerError> {
    let start = Instant::now();
    features.validate()?;
    let (w, h) = (features.width, features.height);
    if params.tiles == 0 {
        let mut set = TileSet::identity(w as u32, h as u32);
        set.report_mut().timing.total_s = start.elapsed().as_secs_f64();
        return Ok(set);
    }
    if params.tiles > MAX_TILES {
        return Err(RollerError::InvalidParams(format!(
            "{} source tiles requested; at most {MAX_TILES} are supported (the set has C⁴ tiles): lower --btf-tiles",
            params.tiles
        )));
    }
    if params.max_seam_ratio.is_nan() || params.max_seam_ratio < 0.0 {
        return Err(RollerError::InvalidParams(format!(
            "max_seam_ratio {} must be a non-negative number",
            params.max_seam_ratio
        )));
    }
    let count = params.tiles as usize;
    // A sample that wraps seamlessly is read on the torus: regions may cross its edges and
    // need not be disjoint, so tiles may be as large as the sample.
    let (ax, ay) = crate::autocorr::axis_statistics(features);
    let toroidal = crate::wrap::is_seamless(features, [ax.period, ay.period]);
    let max_size = if toroidal {
        w.min(h).max(max_tile_size(w, h, count))
    } else {
        max_tile_size(w, h, count)
    };
    if max_size < MIN_TILE_SIZE {
        return Err(RollerError::InvalidParams(format!(
            "a {w}×{h} sample cannot hold {count} disjoint tiles of at least {MIN_TILE_SIZE} texels; lower --btf-tiles"
        )));
    }
    let gbar = features.neighbour_difference() as f64;
    let sizes = crate::autocorr::plan_sizes(ax, ay, w, h, toroidal);
    let sample = features;
    let wrapped_features;
    let features = if toroidal {
        let pad = max_size + overlap_for(max_size);
        wrapped_features = crate::wrap::wrapped(sample, pad, pad);
        &wrapped_features
    } else {
        sample
    };
    let placement_for = |t: usize| {
        if toroidal {
            Placement::Torus {
                width: w,
                height: h,
                min_separation: (t / 4).max(overlap_for(t)).min(w.min(h) / 2).max(1),
            }
        } else {
            Placement::Disjoint
        }
    };
    let bounds_s = start.elapsed().as_secs_f64();

    let search_start = Instant::now();
    let candidates = params.candidates.max(1) as usize;
    let search = |t: usize| search_size_in(features, t, count, candidates, gbar, &placement_for(t));
    let mut tried = 0u32;
    let min_size;
    let chosen: SizeResult = if params.tile_size > 0 {
        let t = params.tile_size as usize;
        if t < MIN_TILE_SIZE || t > max_size {
            return Err(RollerError::InvalidParams(format!(
                "tile size {t} is outside {MIN_TILE_SIZE}..={max_size} for {count} tiles in a {w}×{h} sample; \
                 choose --btf-tile-size in that range or 0 to detect"
            )));
        }
        min_size = t;
        tried = 1;
        search(t).ok_or_else(|| {
            RollerError::InvalidParams(format!(
                "no {count} disjoint {t}-texel tiles fit the {w}×{h} sample; lower --btf-tile-size or --btf-tiles"
            ))
        })?
    } else {
        // Families of sizes, tried in increasing order; one family per period multiple.
        let mut families: Vec<Vec<usize>> = Vec::new();
        if sizes.step > 1 && sizes.min_size <= max_size {
            let mut k = sizes.min_size / sizes.step;
            while k * sizes.step <= max_size {
                let centre = k * sizes.step;
                // On the torus the step is exact (it divides the sample); otherwise the period
                // may fall between texels and neighbours of its multiples are tried too.
                let spread = if toroidal { 0 } else { 2 };
                families.push(
                    (centre.saturating_sub(spread)..=centre + spread)
                        .filter(|&t| (MIN_TILE_SIZE..=max_size).contains(&t))
                        .collect(),
                );
                k += 1;
            }
            min_size = families
                .first()
                .and_then(|f| f.first().copied())
                .unwrap_or(sizes.min_size);
        } else {
            min_size = sizes.min_size.min(max_size);
            families.extend((min_size..=max_size).map(|t| vec![t]));
        }
        let mut best: Option<SizeResult> = None;
        for family in families {
            tried += family.len() as u32;
            let results: Vec<SizeResult> = family.par_iter().filter_map(|&t| search(t)).collect();
            let family_best = results
                .into_iter()
                .min_by(|a, b| a.score.total_cmp(&b.score).then(a.size.cmp(&b.size)));
            if let Some(fb) = family_best {
                let accept = fb.score <= params.max_seam_ratio;
                if best.as_ref().is_none_or(|b| fb.score < b.score) {
                    best = Some(fb);
                }
                if accept {
                    break;
                }
            }
        }
        best.ok_or_else(|| {
            RollerError::InvalidParams(format!(
                "no size in {min_size}..={max_size} admits {count} disjoint tiles in the {w}×{h} sample; lower --btf-tiles"
            ))
        })?
    };
    let search_s = search_start.elapsed().as_secs_f64();

    let tiles_start = Instant::now();
    let t = chosen.size;
    let band = if params.seam_band > 0 {
        params.seam_band as usize
    } else {
        (t / 4).max(2)
    };
    let mut chosen = chosen;
    if count >= 2
        && let Some(better) = crate::select::select_sources(
            features,
            &chosen.pool,
            count,
            sizes.step,
            chosen.overlap,
            band,
            gbar,
            &placement_for(t),
        )
    {
        chosen.score = better.iter().map(|t| t.q).sum::<f64>() / count as f64;
        chosen.tiles = better;
    }
    // On the torus the maps point into the wrapped copy: fold them back into the sample.
    let fold = |x: usize, y: usize| -> u32 { (x % w) as u32 | (((y % h) as u32) << 16) };
    let sources: Vec<Vec<u32>> = chosen
        .tiles
        .iter()
        .map(|tile| {
            tile.map
                .iter()
                .map(|&(x, y)| x as u32 | ((y as u32) << 16))
                .collect()
        })
        .collect();
    let toroidal_max = chosen
        .tiles
        .iter()
        .map(|t| t.max_texel_cost)
        .fold(0.0, f64::max);
    let (maps, corner_seam_cost, cross_max) = if count == 1 {
        (
            chosen.tiles[0]
                .map
                .iter()
                .map(|&(x, y)| fold(x as usize, y as usize))
                .collect(),
            0.0,
            0.0,
        )
    } else {
        let set = CornerSet::new(features, sources, t, band);
        let c = count;
        let mut sum = 0.0;
        let mut n = 0usize;
        for a in 0..c {
            for b in 0..c {
                if a != b {
                    sum += set.v_cost[a * c + b] + set.h_cost[a * c + b];
                    n += 2;
                }
            }
        }
        // Kwatra costs count both flanking texels: halve to compare with q.
        let per_step = sum / (n.max(1) * t) as f64 / 2.0;
        let maps = set
            .build_maps()
            .into_iter()
            .map(|p| fold((p & 0xffff) as usize, (p >> 16) as usize))
            .collect();
        (maps, per_step / gbar.max(1e-30), set.max_step_cost)
    };
    let tiles_s = tiles_start.elapsed().as_secs_f64();
    let report = AnalysisReport {
        tile_size: t as u32,
        overlap: chosen.overlap as u32,
        source_tiles: count as u32,
        seam_cost: chosen.score,
        source_costs: chosen.tiles.iter().map(|t| t.q).collect(),
        source_origins: chosen
            .tiles
            .iter()
            .map(|t| [t.origin_x as u32, t.origin_y as u32])
            .collect(),
        corner_seam_cost,
        max_seam_step_cost: toroidal_max.max(cross_max),
        neighbour_difference: gbar,
        period: [
            sizes.x.period.map(|p| p as u32),
            sizes.y.period.map(|p| p as u32),
        ],
        correlation_length: [sizes.x.correlation_length, sizes.y.correlation_length],
        size_range: [min_size as u32, max_size as u32],
        toroidal,
        size_step: sizes.step as u32,
        sizes_tried: tried,
        timing: AnalysisTiming {
            bounds_s,
            search_s,
            tiles_s,
            total_s: start.elapsed().as_secs_f64(),
        },
    };
    Ok(TileSet::from_parts(
        t as u32,
        t as u32,
        count as u32,
        params.seed,
        (w as u32, h as u32),
        maps,
        report,
    ))
}
