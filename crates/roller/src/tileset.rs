//! The synthesis side: a tile set (coordinate maps, colour count, seed) and its stateless O(1)
//! lookup, plus the on-disk cache format.

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::hash::{corner_hash, pick, seed_key};
use crate::{AnalysisParams, AnalysisReport, RollerError};

/// Bump when the file layout changes: old files are then refused as corrupt (and rebuilt).
pub const FORMAT_VERSION: u32 = 3;
/// Bump when the analysis changes what it finds (3: regularity analysis, motif-aligned
/// synthesis of regular samples). [`fingerprint`] covers it, so caches from an older analysis
/// stop matching and are re-analysed.
pub const ANALYSIS_VERSION: u32 = 3;
const MAGIC: &[u8; 8] = b"BTFROLL\0";

/// The largest tile-set file read: a set stores a header and a few bytes per texel of its
/// tiles (about 2 MiB for six tiles of 512²), so anything beyond this is not one of ours.
pub const MAX_TILESET_BYTES: u64 = 256 << 20;

/// A complete tile set: the enlarged texture at integer texel (x, y) is the sample texel
/// [`TileSet::lookup`]`(x, y)`, for every slice alike.
///
/// With C colours (C = the number of distinct toroidal source tiles) the set holds all C⁴
/// corner tiles; lattice point (i, j) gets colour `pick(hash(seed, i, j), C)`, and tile (i, j),
/// covering texels `[i·t, (i+1)·t) × [j·t, (j+1)·t)`, is the one whose corners NW = (i, j),
/// NE = (i+1, j), SW = (i, j+1), SE = (i+1, j+1) have those colours. Neighbouring tiles hash the
/// same shared corners, so they always agree; the set is complete, so a tile always exists.
/// C = 1 is one toroidal tile repeated; [`TileSet::identity`] repeats the sample unchanged.
#[derive(Clone, Debug)]
pub struct TileSet {
    tile_width: u32,
    tile_height: u32,
    colours: u32,
    seed: u64,
    key: u64,
    div_x: FastDiv,
    div_y: FastDiv,
    sample_width: u32,
    sample_height: u32,
    /// Tile-major maps, `(id · th + y) · tw + x`, packed `sx | sy << 16`.
    maps: Vec<u32>,
    fingerprint: u64,
    report: AnalysisReport,
}

/// Equal when they map every texel alike and report the same analysis; wall-clock timings
/// are ignored, so two runs of a deterministic analysis compare equal, and so is the
/// repetition measure, which was taken on the tiling of the analysis seed (see
/// [`TileSet::reseeded`]).
impl PartialEq for TileSet {
    fn eq(&self, other: &Self) -> bool {
        let untimed = |r: &AnalysisReport| AnalysisReport {
            timing: Default::default(),
            repetition: 0.0,
            ..r.clone()
        };
        self.tile_width == other.tile_width
            && self.tile_height == other.tile_height
            && self.colours == other.colours
            && self.seed == other.seed
            && self.sample_width == other.sample_width
            && self.sample_height == other.sample_height
            && self.fingerprint == other.fingerprint
            && self.maps == other.maps
            && untimed(&self.report) == untimed(&other.report)
    }
}

/// What the file stores besides the maps.
#[derive(Serialize, Deserialize)]
struct Header {
    format_version: u32,
    fingerprint: String,
    tile_width: u32,
    tile_height: u32,
    colours: u32,
    seed: u64,
    sample_width: u32,
    sample_height: u32,
    tile_count: u64,
    body_checksum: String,
    report: AnalysisReport,
}

impl TileSet {
    /// Assembles a tile set; `maps` must hold `colours⁴` (or 1 when `colours` = 1) tiles.
    pub(crate) fn from_parts(
        tile_width: u32,
        tile_height: u32,
        colours: u32,
        seed: u64,
        sample: (u32, u32),
        maps: Vec<u32>,
        report: AnalysisReport,
    ) -> TileSet {
        debug_assert_eq!(
            maps.len() as u64,
            tile_count(colours) * tile_width as u64 * tile_height as u64
        );
        TileSet {
            tile_width,
            tile_height,
            colours,
            seed,
            key: seed_key(seed),
            div_x: FastDiv::new(tile_width),
            div_y: FastDiv::new(tile_height),
            sample_width: sample.0,
            sample_height: sample.1,
            maps,
            fingerprint: 0,
            report,
        }
    }

    /// No synthesis: the `width × height` sample repeats as it is (`--btf-tiles 0`).
    pub fn identity(width: u32, height: u32) -> TileSet {
        let (w, h) = (width.clamp(1, 65_535), height.clamp(1, 65_535));
        let maps = (0..h)
            .flat_map(|y| (0..w).map(move |x| x | (y << 16)))
            .collect();
        let report = AnalysisReport {
            tile_size: w.max(h),
            ..AnalysisReport::default()
        };
        TileSet::from_parts(w, h, 1, 0, (w, h), maps, report)
    }

    /// The sample texel `(sx, sy)` shown at integer texel (x, y) of the enlarged texture, for
    /// any x, y (negative included). Pure, stateless and O(1): two Euclidean divisions (in f64,
    /// exact), four independent hash mixes and one table read.
    #[inline]
    pub fn lookup(&self, x: i64, y: i64) -> (u32, u32) {
        let (tw, th) = (self.tile_width as usize, self.tile_height as usize);
        let (i, lx) = self.div_x.div_rem(x);
        let (j, ly) = self.div_y.div_rem(y);
        let id = if self.colours == 1 {
            0
        } else {
            self.tile_id(i, j)
        };
        let p = self.maps[(id * th + ly as usize) * tw + lx as usize];
        (p & 0xffff, p >> 16)
    }

    /// [`TileSet::lookup`] at (x, y), (x + 1, y), (x, y + 1) and (x + 1, y + 1), the four taps of a
    /// bilinear filter: one tile computation when the quad lies inside one tile (the common case).
    #[inline]
    pub fn lookup_quad(&self, x: i64, y: i64) -> [(u32, u32); 4] {
        let (tw, th) = (self.tile_width as usize, self.tile_height as usize);
        let (i, lx) = self.div_x.div_rem(x);
        let (j, ly) = self.div_y.div_rem(y);
        let (lx, ly) = (lx as usize, ly as usize);
        if lx + 1 >= tw || ly + 1 >= th {
            return [
                self.lookup(x, y),
                self.lookup(x + 1, y),
                self.lookup(x, y + 1),
                self.lookup(x + 1, y + 1),
            ];
        }
        let id = if self.colours == 1 {
            0
        } else {
            self.tile_id(i, j)
        };
        let row = (id * th + ly) * tw + lx;
        let at = |k: usize| {
            let p = self.maps[k];
            (p & 0xffff, p >> 16)
        };
        [at(row), at(row + 1), at(row + tw), at(row + tw + 1)]
    }

    /// The same tiles with another corner hash seed, e.g. one per material instance, so that
    /// two surfaces using one analysis do not show the same tiling. The analysis itself does
    /// not depend on the seed; the report's repetition measure is the analysis seed's.
    pub fn reseeded(&self, seed: u64) -> TileSet {
        let mut set = self.clone();
        set.seed = seed;
        set.key = seed_key(seed);
        set
    }

    /// The tile id at tile coordinates (i, j): `((nw·C + ne)·C + sw)·C + se`.
    #[inline]
    pub fn tile_id(&self, i: i64, j: i64) -> usize {
        let c = self.colours;
        let (i1, j1) = (i.wrapping_add(1), j.wrapping_add(1));
        let nw = pick(corner_hash(self.key, i, j), c);
        let ne = pick(corner_hash(self.key, i1, j), c);
        let sw = pick(corner_hash(self.key, i, j1), c);
        let se = pick(corner_hash(self.key, i1, j1), c);
        (((nw * c + ne) * c + sw) * c + se) as usize
    }

    /// Colour of lattice point (i, j) (the corner shared by the four tiles around it).
    pub fn corner_colour(&self, i: i64, j: i64) -> u32 {
        pick(corner_hash(self.key, i, j), self.colours)
    }

    /// The map of tile `id`: `(sx, sy)` for local (x, y) at index `y · tile_width + x`.
    pub fn tile_map(&self, id: usize) -> impl Iterator<Item = (u32, u32)> + '_ {
        let n = (self.tile_width * self.tile_height) as usize;
        self.maps[id * n..(id + 1) * n]
            .iter()
            .map(|&p| (p & 0xffff, p >> 16))
    }

    /// Tile width in texels.
    pub fn tile_width(&self) -> u32 {
        self.tile_width
    }
    /// Tile height in texels (equal to the width except for [`TileSet::identity`]).
    pub fn tile_height(&self) -> u32 {
        self.tile_height
    }
    /// Colours per corner (= distinct toroidal source tiles); 1 means plain repetition.
    pub fn colours(&self) -> u32 {
        self.colours
    }
    /// Number of tiles in the set (C⁴, or 1).
    pub fn tile_count(&self) -> usize {
        tile_count(self.colours) as usize
    }
    /// Seed of the corner hash.
    pub fn seed(&self) -> u64 {
        self.seed
    }
    /// Sample size the maps point into.
    pub fn sample_size(&self) -> (u32, u32) {
        (self.sample_width, self.sample_height)
    }
    /// Whether this set merely repeats the sample (no synthesis).
    pub fn is_identity(&self) -> bool {
        self.colours == 1
            && (self.tile_width, self.tile_height) == (self.sample_width, self.sample_height)
            && self.maps.iter().enumerate().all(|(k, &p)| {
                p == (k as u32 % self.tile_width) | ((k as u32 / self.tile_width) << 16)
            })
    }
    /// What the analysis found and how long it took.
    pub fn report(&self) -> &AnalysisReport {
        &self.report
    }
    pub(crate) fn report_mut(&mut self) -> &mut AnalysisReport {
        &mut self.report
    }
    /// Fingerprint of the dataset and parameters this set was made for (0 = not set).
    pub fn fingerprint(&self) -> u64 {
        self.fingerprint
    }
    /// Records the fingerprint (see [`fingerprint`]) that [`TileSet::save`] writes.
    pub fn set_fingerprint(&mut self, fingerprint: u64) {
        self.fingerprint = fingerprint;
    }

    /// Writes the set atomically: a temporary file in the same folder, flushed to disk, then
    /// renamed over `path`, so a crash never leaves a half-written cache behind.
    pub fn save(&self, path: &Path) -> Result<(), RollerError> {
        let io = |source| RollerError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut body = Vec::with_capacity(self.maps.len() * 4);
        for &p in &self.maps {
            body.extend_from_slice(&p.to_le_bytes());
        }
        let header = Header {
            format_version: FORMAT_VERSION,
            fingerprint: format!("{:016x}", self.fingerprint),
            tile_width: self.tile_width,
            tile_height: self.tile_height,
            colours: self.colours,
            seed: self.seed,
            sample_width: self.sample_width,
            sample_height: self.sample_height,
            tile_count: tile_count(self.colours),
            body_checksum: format!("{:016x}", crate::hash::fnv1a64(&body)),
            report: self.report.clone(),
        };
        let header = serde_json::to_vec(&header).map_err(|e| io(std::io::Error::other(e)))?;
        let write = || -> std::io::Result<()> {
            let mut f = fileio::AtomicFile::new(path)?;
            f.write_all(MAGIC)?;
            f.write_all(&FORMAT_VERSION.to_le_bytes())?;
            f.write_all(&(header.len() as u64).to_le_bytes())?;
            f.write_all(&header)?;
            f.write_all(&body)?;
            f.commit()
        };
        write().map_err(io)
    }

    /// Reads a set written by [`TileSet::save`] (at most [`MAX_TILESET_BYTES`]); fails unless its fingerprint is
    /// `expected_fingerprint` and the file is intact.
    pub fn load(path: &Path, expected_fingerprint: u64) -> Result<TileSet, RollerError> {
        let bytes = fileio::read_limited(path, "tile-set file", MAX_TILESET_BYTES)?;
        let corrupt = |reason: String| RollerError::Corrupt {
            path: path.to_path_buf(),
            reason,
        };
        if bytes.len() < 20 || &bytes[..8] != MAGIC {
            return Err(corrupt("not a roller tile-set file".into()));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != FORMAT_VERSION {
            return Err(corrupt(format!(
                "format version {version}, this build reads {FORMAT_VERSION}"
            )));
        }
        let header_len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
        let header_end = 20u64
            .checked_add(header_len)
            .filter(|&e| e <= bytes.len() as u64)
            .ok_or_else(|| corrupt("truncated header".into()))? as usize;
        let header: Header = serde_json::from_slice(&bytes[20..header_end])
            .map_err(|e| corrupt(format!("unreadable header: {e}")))?;
        let found = u64::from_str_radix(&header.fingerprint, 16)
            .map_err(|_| corrupt("unreadable fingerprint".into()))?;
        if found != expected_fingerprint {
            return Err(RollerError::FingerprintMismatch {
                path: path.to_path_buf(),
                expected: expected_fingerprint,
                found,
            });
        }
        let body = &bytes[header_end..];
        let checksum = format!("{:016x}", crate::hash::fnv1a64(body));
        if checksum != header.body_checksum {
            return Err(corrupt("checksum mismatch".into()));
        }
        let (tw, th, c) = (header.tile_width, header.tile_height, header.colours);
        if tw == 0
            || th == 0
            || c == 0
            || c > crate::MAX_TILES
            || header.tile_count != tile_count(c)
        {
            return Err(corrupt(format!(
                "inconsistent header: tiles {tw}×{th}, {c} colours, {} tiles",
                header.tile_count
            )));
        }
        let texels = tile_count(c)
            .checked_mul(tw as u64 * th as u64)
            .ok_or_else(|| corrupt("tile count overflows".into()))?;
        if body.len() as u64 != texels * 4 {
            return Err(corrupt(format!(
                "body holds {} bytes, expected {}",
                body.len(),
                texels * 4
            )));
        }
        let maps: Vec<u32> = body
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if let Some(p) = maps
            .iter()
            .find(|&&p| (p & 0xffff) >= header.sample_width || (p >> 16) >= header.sample_height)
        {
            return Err(corrupt(format!(
                "map entry ({}, {}) lies outside the {}×{} sample",
                p & 0xffff,
                p >> 16,
                header.sample_width,
                header.sample_height
            )));
        }
        let mut set = TileSet::from_parts(
            tw,
            th,
            c,
            header.seed,
            (header.sample_width, header.sample_height),
            maps,
            header.report,
        );
        set.fingerprint = found;
        Ok(set)
    }
}

/// Euclidean division by a fixed positive divisor without a 64-bit `idiv` (tens of cycles):
/// a multiply by a precomputed reciprocal, as compilers do for constant divisors.
#[derive(Clone, Copy, Debug)]
pub struct FastDiv {
    d: i64,
    /// ⌈2^(32+l) / d⌉ with l = ⌈log₂ d⌉ (at most 33 bits).
    m: u64,
    shift: u32,
    /// `k·d ≈ 2³⁰` shifts |x| < 2²⁹ onto 0 ≤ u < 2³¹.
    k: i64,
}

impl FastDiv {
    /// Divisor `d` ≥ 1 (0 is taken as 1).
    pub fn new(d: u32) -> FastDiv {
        let d = d.max(1) as u64;
        let l = 64 - (d - 1).leading_zeros();
        let m = ((1u128 << (32 + l)).div_ceil(d as u128)) as u64;
        FastDiv {
            d: d as i64,
            m,
            shift: 32 + l,
            k: (1i64 << 30) / d as i64,
        }
    }

    /// `(x.div_euclid(d), x.rem_euclid(d))`. Exact for every x: for |x| < 2²⁹ (Granlund &
    /// Montgomery's round-up method, N = 32: ⌊u·m / 2^(32+l)⌋ = ⌊u/d⌋ for all u < 2³², and
    /// u·m < 2⁶⁴ for u < 2³¹), beyond that by plain division.
    #[inline(always)]
    pub fn div_rem(&self, x: i64) -> (i64, i64) {
        if x.unsigned_abs() >= 1 << 29 {
            return (x.div_euclid(self.d), x.rem_euclid(self.d));
        }
        let u = (x + self.k * self.d) as u64;
        let q = (u * self.m) >> self.shift;
        let r = u - q * self.d as u64;
        (q as i64 - self.k, r as i64)
    }
}

fn tile_count(colours: u32) -> u64 {
    (colours as u64).pow(4)
}

/// A stable fingerprint of a dataset and the analysis parameters, for the on-disk cache.
///
/// `dataset_id` should name everything about the features that the parameters do not: e.g.
/// the dataset path and its manifest or file list, the slice subset and the component count.
/// Includes [`FORMAT_VERSION`] and [`ANALYSIS_VERSION`], so caches from an older analysis stop
/// matching.
pub fn fingerprint(dataset_id: &str, params: &AnalysisParams) -> u64 {
    let text = format!(
        "roller v{FORMAT_VERSION} analysis {ANALYSIS_VERSION}\ndataset {dataset_id}\ntiles {}\ntile_size {}\nseed {}\nmax_seam_ratio {:?}\nseam_band {}\ncandidates {}\nlattice_mode {:?}\n",
        params.tiles,
        params.tile_size,
        params.seed,
        params.max_seam_ratio,
        params.seam_band,
        params.candidates,
        params.lattice_mode,
    );
    crate::hash::fnv1a64(text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::FastDiv;
    use proptest::prelude::*;

    fn check(x: i64, d: i64) {
        assert_eq!(
            FastDiv::new(d as u32).div_rem(x),
            (x.div_euclid(d), x.rem_euclid(d)),
            "x {x} d {d}"
        );
    }

    proptest! {
        #[test]
        fn fast_division_is_euclidean(x in any::<i64>(), small in -100_000i64..100_000, d in 1i64..65_536) {
            check(x, d);
            check(small, d);
            check(x >> 12, d);
            check(x >> 35, d);
        }
    }

    #[test]
    fn fast_division_edges() {
        for d in [1i64, 2, 3, 7, 33, 255, 256, 65_535] {
            for base in [
                0i64,
                1 << 29,
                -(1 << 29),
                1 << 30,
                -(1 << 30),
                1 << 52,
                -(1 << 52),
                i64::MAX,
                i64::MIN,
                1 << 40,
            ] {
                for k in -3i64..=3 {
                    check(base.saturating_add(k * d).saturating_add(k), d);
                    check(base.saturating_add(k), d);
                }
            }
        }
    }
}
