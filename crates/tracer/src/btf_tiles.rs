//! The roller tile set of a BTF dataset: control features from a spread subset of slices (through
//! `btf`), the Roller analysis (through `roller`), and the on-disk cache that makes the analysis a
//! once-per-dataset cost (DESIGN.md §7). `btf` and `roller` know nothing of each other; this is
//! where they meet.

use btf::Btf;
use roller::{AnalysisParams, FeatureImage, TileSet};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// What to build.
#[derive(Clone, Debug, PartialEq)]
pub struct TileOptions {
    /// Distinct toroidal source tiles (`--btf-tiles`); 0 = no synthesis, the sample repeats.
    pub tiles: u32,
    /// Tile side in texels (`--btf-tile-size`); 0 = detect.
    pub tile_size: u32,
    /// Seed of the aperiodic tiling.
    pub seed: u64,
    /// Where to keep analysed tile sets; `None` = next to the dataset, falling back to the
    /// user's cache folder when the dataset folder is read-only.
    pub cache_dir: Option<PathBuf>,
}

impl Default for TileOptions {
    fn default() -> Self {
        TileOptions {
            tiles: 2,
            tile_size: 0,
            seed: 0,
            cache_dir: None,
        }
    }
}

/// Where a tile set came from.
#[derive(Clone, Debug, PartialEq)]
pub enum TileOrigin {
    /// `--btf-tiles 0`: no analysis.
    Identity,
    /// Read from the on-disk cache.
    Cached(PathBuf),
    /// Analysed now (and saved to the path, when that worked).
    Analysed {
        /// Where it was saved, if it was.
        saved: Option<PathBuf>,
        /// Time to read the feature slices.
        features: Duration,
        /// Time of the analysis.
        analysis: Duration,
    },
}

/// Feature components kept by the PCA: enough to tell threads from gaps and highlights from
/// shadow, few enough for fast seam costs.
const COMPONENTS: usize = 12;
/// Directions per set (light and view) in the feature subset: 6 × 6 = 36 slices.
const SUBSET: usize = 6;
/// Grazing slices are the noisiest and the least seen; keep them out of the features.
const MAX_THETA_DEG: f32 = 65.0;

/// Up to `n` indices of `dirs` with θ ≤ [`MAX_THETA_DEG`], spread by farthest-point selection
/// from the most frontal direction.
fn spread(angles: &[(f32, f32)], dirs: &[glam::Vec3], n: usize) -> Vec<usize> {
    let ok: Vec<usize> = (0..dirs.len())
        .filter(|&i| angles[i].0 <= MAX_THETA_DEG)
        .collect();
    let pool = if ok.is_empty() {
        (0..dirs.len()).collect()
    } else {
        ok
    };
    let Some(&first) = pool
        .iter()
        .max_by(|&&a, &&b| dirs[a].z.total_cmp(&dirs[b].z))
    else {
        return Vec::new();
    };
    let mut chosen = vec![first];
    while chosen.len() < n.min(pool.len()) {
        let next = pool
            .iter()
            .copied()
            .filter(|i| !chosen.contains(i))
            .max_by(|&a, &b| {
                let da = chosen
                    .iter()
                    .map(|&c| dirs[a].dot(dirs[c]))
                    .fold(-2.0, f32::max);
                let db = chosen
                    .iter()
                    .map(|&c| dirs[b].dot(dirs[c]))
                    .fold(-2.0, f32::max);
                // Smallest maximal cosine = farthest from everything chosen.
                db.total_cmp(&da)
            });
        match next {
            Some(i) => chosen.push(i),
            None => break,
        }
    }
    chosen
}

/// The (light, view) pairs whose slices drive the analysis.
pub fn feature_pairs(btf: &Btf) -> Vec<(u32, u32)> {
    let src = btf.source();
    let lights = spread(src.lights().angles_deg(), src.lights().directions(), SUBSET);
    let views = spread(src.views().angles_deg(), src.views().directions(), SUBSET);
    let mut pairs = Vec::with_capacity(lights.len() * views.len());
    for &l in &lights {
        for &v in &views {
            pairs.push((l as u32, v as u32));
        }
    }
    pairs
}

/// The features of `btf`: from the spatial factors of a factored file (a PCA of all its slices,
/// [`btf::Factors::spatial_features`], nothing decoded), else from the decoded feature slices.
pub fn features(btf: &Btf) -> Result<FeatureImage, crate::TracerError> {
    let src = btf.source();
    let (w, h) = (src.width() as usize, src.height() as usize);
    if let Some((channels, data)) = btf
        .factors()
        .and_then(|f| f.spatial_features(COMPONENTS / 3))
    {
        return Ok(FeatureImage::new(w, h, channels, data)?);
    }
    slice_features(btf)
}

/// Decodes the feature slices (outside the cache: they are read once) and builds the features
/// (log-compressed, then PCA): what a folder of raw slices gets, and the reference the
/// factor-based features are compared with.
pub fn slice_features(btf: &Btf) -> Result<FeatureImage, crate::TracerError> {
    use rayon::prelude::*;
    let src = btf.source();
    let (w, h) = (src.width() as usize, src.height() as usize);
    let slices: Vec<Vec<[f32; 3]>> = feature_pairs(btf)
        .par_iter()
        .map(|&(l, v)| {
            let s = src.decode(l, v)?;
            let mut px = Vec::with_capacity(w * h);
            for y in 0..h as u32 {
                for x in 0..w as u32 {
                    px.push(s.texel(x, y));
                }
            }
            Ok(px)
        })
        .collect::<Result<_, btf::BtfError>>()?;
    Ok(FeatureImage::from_slices(w, h, &slices, COMPONENTS)?)
}

/// Identifies the dataset's features for the cache: its size, geometry and the content of its
/// frontal slice. Not its path, so a copied or cloned dataset keeps its cached analysis.
fn dataset_id(btf: &Btf) -> Result<String, crate::TracerError> {
    let src = btf.source();
    let (l, v) = btf.frontal();
    let frontal = src.decode(l, v)?;
    // FNV-1a over the frontal slice's texels: cheap, and different data almost surely differ.
    let mut fnv = roller::hash::Fnv1a64::new();
    for y in 0..src.height() {
        for x in 0..src.width() {
            for c in frontal.texel(x, y) {
                fnv.write(&c.to_bits().to_le_bytes());
            }
        }
    }
    let h = fnv.finish();
    Ok(format!(
        "frontal {h:016x} | {} | {} bytes | {}x{} | {}x{} slices | {} | components {COMPONENTS}",
        src.format_name(),
        src.size_on_disk(),
        src.width(),
        src.height(),
        src.lights().len(),
        src.views().len(),
        match btf.factors() {
            Some(_) => "features from the spatial factors".to_string(),
            None => format!("pairs {:?}", feature_pairs(btf)),
        },
    ))
}

fn explicit_cache_error(d: &Path, e: String) -> crate::TracerError {
    crate::TracerError::Settings(format!(
        "--btf-tile-cache {}: cannot store the tile set there ({e}); give a writable folder \
         or leave the option out",
        d.display()
    ))
}

fn user_cache_dir() -> Option<PathBuf> {
    if let Some(x) = std::env::var_os("XDG_CACHE_HOME").filter(|x| !x.is_empty()) {
        return Some(PathBuf::from(x).join("btf-trace"));
    }
    std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache").join("btf-trace"))
}

fn candidate_dirs(dataset: &Path, opts: &TileOptions) -> Vec<PathBuf> {
    match &opts.cache_dir {
        Some(d) => vec![d.clone()],
        None => {
            // Beside a `.btf` file, inside a dataset folder.
            let base = match dataset.parent() {
                Some(p) if dataset.is_file() => p,
                _ => dataset,
            };
            let mut v = vec![base.join(".btf-trace")];
            v.extend(user_cache_dir());
            v
        }
    }
}

/// The tile set for `btf` under `opts`: identity for 0 tiles, else from the cache when an
/// intact file with the same fingerprint exists, else analysed now and cached.
pub fn tile_set(
    btf: &Btf,
    opts: &TileOptions,
) -> Result<(TileSet, TileOrigin), crate::TracerError> {
    let src = btf.source();
    if opts.tiles == 0 {
        return Ok((
            TileSet::identity(src.width(), src.height()),
            TileOrigin::Identity,
        ));
    }
    let params = AnalysisParams {
        tiles: opts.tiles,
        tile_size: opts.tile_size,
        seed: opts.seed,
        ..AnalysisParams::default()
    };
    // An explicit folder is a request: failing it silently would redo the analysis on every
    // render without saying why. Checked before the analysis, which may take a while.
    if let Some(d) = &opts.cache_dir {
        std::fs::create_dir_all(d).map_err(|e| explicit_cache_error(d, e.to_string()))?;
    }
    let fp = roller::fingerprint(&dataset_id(btf)?, &params);
    let file = format!("tiles-{fp:016x}.roll");
    let dirs = candidate_dirs(src.root(), opts);
    for d in &dirs {
        let p = d.join(&file);
        if p.exists() {
            match TileSet::load(&p, fp) {
                Ok(t) => return Ok((t, TileOrigin::Cached(p))),
                // A stale or damaged cache is rebuilt, not an error: it is ours, not the user's.
                Err(e) => eprintln!("warning: ignoring tile cache {}: {e}", p.display()),
            }
        }
    }
    let t0 = Instant::now();
    let feats = features(btf)?;
    let features_time = t0.elapsed();
    let t1 = Instant::now();
    let mut tiles = roller::analyze(&feats, &params)?;
    let analysis_time = t1.elapsed();
    tiles.set_fingerprint(fp);
    let mut saved = None;
    if let Some(d) = &opts.cache_dir {
        tiles
            .save(&d.join(&file))
            .map_err(|e| explicit_cache_error(d, e.to_string()))?;
        saved = Some(d.join(&file));
    } else {
        for d in &dirs {
            if std::fs::create_dir_all(d).is_ok() && tiles.save(&d.join(&file)).is_ok() {
                saved = Some(d.join(&file));
                break;
            }
        }
    }
    Ok((
        tiles,
        TileOrigin::Analysed {
            saved,
            features: features_time,
            analysis: analysis_time,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    #[test]
    fn spread_starts_frontal_and_keeps_apart() {
        let set = btf::DirectionSet::bonn();
        let picked = spread(set.angles_deg(), set.directions(), 6);
        assert_eq!(picked.len(), 6);
        assert_eq!(set.angles_deg()[picked[0]].0, 0.0);
        for (k, &a) in picked.iter().enumerate() {
            assert!(set.angles_deg()[a].0 <= MAX_THETA_DEG);
            for &b in &picked[k + 1..] {
                assert_ne!(a, b);
                // Farthest-point picks on Bonn's rings are at least 30° apart.
                let cos = set.directions()[a].dot(set.directions()[b]);
                assert!(cos < 30f32.to_radians().cos() + 1e-4, "{a} {b} too close");
            }
        }
    }

    fn demo_fabric() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/btf/fabric")
    }

    /// A factored file's features come from its spatial factors (no slice decoded) and give a
    /// valid tile set: the asked-for number of source tiles inside the sample, and every lookup of
    /// the enlarged texture a texel of the sample. Prints how it compares with the slice-based
    /// features of the raw folder it was compressed from (time, chosen origins).
    #[test]
    fn factored_features_give_a_valid_tile_set() {
        let raw = Btf::open(&demo_fabric(), btf::BtfOptions::default()).unwrap();
        let opts = btf::CompressOptions {
            rank: btf::Rank::Components(8),
            ..Default::default()
        };
        let (file, _) = btf::compress(&**raw.source(), &opts, &|_, _, _| {}).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("fabric-k8.btf");
        file.save(&path).unwrap();
        let fac = Btf::open(&path, btf::BtfOptions::default()).unwrap();
        let (w, h) = (fac.width(), fac.height());

        let t0 = Instant::now();
        let from_factors = features(&fac).unwrap();
        let factor_time = t0.elapsed();
        assert_eq!(from_factors.channels, COMPONENTS);
        assert_eq!(
            (from_factors.width, from_factors.height),
            (w as usize, h as usize)
        );
        // Not the slice path: that one is log-compressed, so the two differ.
        let from_slices = slice_features(&fac).unwrap();
        assert_ne!(from_factors.data, from_slices.data);

        let t1 = Instant::now();
        let raw_features = slice_features(&raw).unwrap();
        let slice_time = t1.elapsed();
        let params = AnalysisParams {
            tiles: 2,
            ..AnalysisParams::default()
        };
        let tiles = roller::analyze(&from_factors, &params).unwrap();
        let reference = roller::analyze(&raw_features, &params).unwrap();
        let r = tiles.report();
        assert_eq!(r.source_origins.len(), 2);
        assert_eq!(tiles.sample_size(), (w, h));
        for &[x, y] in &r.source_origins {
            assert!(
                x < w && y < h,
                "origin ({x}, {y}) outside the {w}×{h} sample"
            );
        }
        for y in -40..(3 * h as i64) {
            for x in -40..(3 * w as i64) {
                let (sx, sy) = tiles.lookup(x, y);
                assert!(sx < w && sy < h, "lookup ({x}, {y}) gave ({sx}, {sy})");
            }
        }
        assert!(r.seam_cost.is_finite());
        eprintln!(
            "features: spatial factors {:.1} ms, decoded slices {:.1} ms; origins {:?} (tile {} px, seam cost {:.3}) vs slices {:?} (tile {} px, seam cost {:.3})",
            factor_time.as_secs_f64() * 1e3,
            slice_time.as_secs_f64() * 1e3,
            r.source_origins,
            r.tile_size,
            r.seam_cost,
            reference.report().source_origins,
            reference.report().tile_size,
            reference.report().seam_cost,
        );
    }
}
