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
use crate::lattice::{Lattice, LatticeReport, Regularity};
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
    /// How the detected lattices steer the synthesis ([`LatticeMode::Auto`] by default).
    #[serde(default)]
    pub lattice_mode: LatticeMode,
}

/// Whether synthesis follows the regularity analysis ([`crate::lattice`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LatticeMode {
    /// Regular samples keep whole motifs (sources aligned to the motif lattice); others get
    /// the Roller's search (which keeps whole periods of an axis-aligned lattice).
    #[default]
    Auto,
    /// Ignore the lattices: the Roller's search for every sample (the behaviour before the
    /// regularity analysis; for comparisons).
    Free,
    /// Align sources to the motif lattice, or else to the fine lattice, whatever the class
    /// (for comparisons on near-regular samples).
    Aligned,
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
            lattice_mode: LatticeMode::Auto,
        }
    }
}

/// Wall-clock time of the analysis phases, in seconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AnalysisTiming {
    /// Neighbour difference and autocorrelation (axis statistics and the 2D lattices).
    pub bounds_s: f64,
    /// Of which the 2D autocorrelation and lattice analysis.
    #[serde(default)]
    pub lattice_s: f64,
    /// Candidate search and toroidal cuts over all sizes tried.
    pub search_s: f64,
    /// Cross seams and tile maps.
    pub tiles_s: f64,
    /// The repetition measure of the result.
    #[serde(default)]
    pub repetition_s: f64,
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
    /// Regularity: class, fine and motif lattices ([`crate::lattice`]).
    #[serde(default)]
    pub lattices: LatticeReport,
    /// What the synthesis does with this sample and why, in one sentence.
    #[serde(default)]
    pub synthesis: String,
    /// Normalised correlation of the enlarged features at the sample period
    /// ([`crate::repetition`]): 1 = plain repetition.
    #[serde(default)]
    pub repetition: f64,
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
    let lattice_start = Instant::now();
    let lattices = crate::lattice::analyse_lattices(features, toroidal);
    let lattice_s = lattice_start.elapsed().as_secs_f64();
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
    // Regular samples: sources aligned to the motif lattice (crate::motif).
    let aligned_lattice: Option<Lattice> = match params.lattice_mode {
        _ if params.tile_size > 0 => None,
        LatticeMode::Free => None,
        LatticeMode::Auto => lattices.motif.clone(),
        LatticeMode::Aligned => lattices.motif.clone().or_else(|| {
            lattices
                .strongest
                .clone()
                .filter(|l| l.b.is_some() || toroidal)
        }),
    };
    let mut aligned: Option<SizeResult> = None;
    if let Some(lat) = &aligned_lattice {
        let periods = lat.axis_periods(toroidal.then_some((w, h)));
        // Fewer sources when the sample cannot hold `count` disjoint whole-motif regions.
        for c in (1..=count).rev() {
            let max_c = if toroidal {
                w.min(h)
            } else {
                max_tile_size(w, h, c)
            };
            let mut next = crate::motif::motif_tile_size(periods, MOTIF_MIN_TILE, max_c);
            let mut best: Option<SizeResult> = None;
            while let Some(t) = next {
                tried += 1;
                if let Some(r) = crate::motif::aligned_search(
                    features,
                    lat,
                    t,
                    c,
                    gbar,
                    &placement_for(t),
                    (w, h),
                ) {
                    let accept = r.score <= params.max_seam_ratio;
                    if best.as_ref().is_none_or(|b| r.score < b.score) {
                        best = Some(r);
                    }
                    if accept {
                        break;
                    }
                }
                next = crate::motif::motif_tile_size(periods, t + 1, max_c);
            }
            if best.is_some() {
                aligned = best;
                break;
            }
        }
        if aligned.is_none() && toroidal && lattices.class == Regularity::Regular {
            // No square tile of whole motifs fits (a non-square sample that is one motif):
            // the sample itself is the pattern's exact repeat.
            let mut set = TileSet::identity(w as u32, h as u32);
            let r = set.report_mut();
            r.toroidal = true;
            r.neighbour_difference = gbar;
            r.period = [ax.period.map(|p| p as u32), ay.period.map(|p| p as u32)];
            r.correlation_length = [ax.correlation_length, ay.correlation_length];
            r.synthesis = format!(
                "plain repetition of the sample: it is regular, but no square tile of whole motifs fits it \
                 (motif axis periods {:?}×{:?} texels), and the {w}×{h} sample is an exact repeat of the pattern",
                periods[0], periods[1]
            );
            r.lattices = lattices;
            r.repetition = 1.0;
            r.timing = AnalysisTiming {
                bounds_s,
                lattice_s,
                total_s: start.elapsed().as_secs_f64(),
                ..Default::default()
            };
            return Ok(set);
        }
    }
    let is_aligned = aligned.is_some();
    let chosen: SizeResult = if let Some(r) = aligned {
        min_size = r.size;
        r
    } else if params.tile_size > 0 {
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
    // Aligned synthesis may find fewer distinct motif copies than sources asked for.
    let count = chosen.tiles.len();
    if count >= 2
        && let Some(better) = crate::select::select_sources(
            features,
            &chosen.pool,
            count,
            if is_aligned { 1 } else { sizes.step },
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
        synthesis: describe(&lattices, is_aligned, count, t, sizes.step),
        lattices,
        repetition: 0.0,
        timing: AnalysisTiming {
            bounds_s,
            lattice_s,
            search_s,
            tiles_s,
            ..Default::default()
        },
    };
    let mut set = TileSet::from_parts(
        t as u32,
        t as u32,
        count as u32,
        params.seed,
        (w as u32, h as u32),
        maps,
        report,
    );
    let repetition_start = Instant::now();
    let repetition = crate::repetition::repetition(&set, sample);
    let r = set.report_mut();
    r.repetition = repetition;
    r.timing.repetition_s = repetition_start.elapsed().as_secs_f64();
    r.timing.total_s = start.elapsed().as_secs_f64();
    Ok(set)
}

/// Smallest tile side of an aligned synthesis: smaller tiles of tiny motifs only add seams.
const MOTIF_MIN_TILE: usize = 16;

/// What the synthesis does with this sample and why.
fn describe(
    lattices: &LatticeReport,
    aligned: bool,
    count: usize,
    t: usize,
    step: usize,
) -> String {
    match (lattices.class, aligned) {
        (Regularity::Regular, true) if count == 1 => format!(
            "repeats whole motifs: the sample is regular and one {t}-texel tile of whole motifs is its exact repeat \
             (every motif-aligned source is the same copy), so the enlargement is the periodic pattern"
        ),
        (_, true) => format!(
            "keeps whole motifs: {count} sources of {t} texels (whole motif cells), their origins differing by lattice \
             vectors, so every seam switches between copies of the same motif texel and never cuts a motif; \
             only the copies' fine detail is randomised"
        ),
        (Regularity::NearRegular, false) if step > 1 => format!(
            "near-regular: tiles of whole {step}-texel periods and sources shifted by whole periods (refined by up \
             to 2 texels), so the lattice phase carries across every seam while the cross seams hide the \
             stochastic variation between cells"
        ),
        (Regularity::NearRegular, false) => {
            "near-regular, but its lattice has no axis period the tiles could \
             span: Roller synthesis as for a stochastic sample (the lattice phase is not kept)"
                .to_string()
        }
        (Regularity::Regular, false) => format!(
            "regular, but no tile of whole motifs fits {count} times into this sample that does not wrap: \
             Roller synthesis of {t}-texel tiles, which may cut motifs (--btf-tiles 1 or 0 keeps them whole \
             where the sample allows)"
        ),
        (_, false) => format!(
            "stochastic: {count} double-toroidal sources from different parts of the sample in an aperiodic \
             corner tiling, which breaks the repetition of the sample"
        ),
    }
}
