//! Bonn UBO2014 binary `.btf` files (DFMF `!DFMF08FCR`, FMF `!FMF12FCER`, `!FMF06FCR`,
//! `!FMF06FC`), read into [`Factors`] and served through [`SliceSource`] like a folder.
//!
//! Layouts and decoding follow Bonn's btflib (`shared/research/btf-formats.md` §1.3): spatial
//! row `x + W·y` with y = 0 the first stored row (the image's top row, which is our slices' row
//! 0), angular row `l + nL·v`, colour models 0, 1, 3, 4, 9, 10, 11, 12, FMF's dynamic-range
//! reduction as log RGB. Cosine flag 1 means cos θ_l is in the data, which is our B as it is;
//! flag 0 means B = value · cos θ_l. Directions are the file's own. The azimuth convention is
//! Bonn's unless a sidecar (`FILE.btf.json`, else `btf.json` beside the file) gives `"azimuth"`.

pub mod color;
mod reader;

use crate::BtfError;
use crate::convention::AzimuthConvention;
use crate::dataset::SliceSource;
use crate::directions::DirectionSet;
use crate::factored::{Factors, Kernels, Side, padded};
use crate::slice::{Encoding, SampleKind, Slice, SliceData};
pub use color::ColorModel;
use glam::Vec3;
pub use reader::{Layout, MAX_BTF_FILE_BYTES, MetaData};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A Bonn `.btf` file: its header and its factors, resident as f32, or as IEEE halves where
/// every value of a side is one and the CPU widens them in registers ([`Factors::half_sides`]).
pub struct Ubo2014File {
    path: PathBuf,
    signature: &'static str,
    layout: Layout,
    meta: MetaData,
    lights: DirectionSet,
    views: DirectionSet,
    width: u32,
    height: u32,
    rotations: usize,
    scalar_sizes: Vec<u8>,
    height_map: Option<(u32, u32)>,
    trailing_bytes: u64,
    convention: AzimuthConvention,
    factors: Arc<Factors>,
    size_on_disk: u64,
}

impl std::fmt::Debug for Ubo2014File {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ubo2014File")
            .field("path", &self.path)
            .field("signature", &self.signature)
            .finish()
    }
}

impl Ubo2014File {
    /// Reads the file at `path` (every count checked against the file's length before anything
    /// is allocated; the factors converted to f32 and checked finite).
    pub fn open(path: &Path) -> Result<Ubo2014File, BtfError> {
        let parsed = reader::parse_file(path)?;
        let size_on_disk = std::fs::metadata(path)
            .map_err(|e| BtfError::io(path, &e))?
            .len();
        let convention = sidecar_convention(path)?;
        Self::from_parsed(parsed, path, size_on_disk, convention)
    }

    /// Reads a file's bytes already in memory (`path` for messages).
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Ubo2014File, BtfError> {
        let parsed = reader::parse(bytes, bytes.len() as u64, path)?;
        Self::from_parsed(parsed, path, bytes.len() as u64, AzimuthConvention::BONN)
    }

    fn from_parsed(
        p: reader::Parsed,
        path: &Path,
        size_on_disk: u64,
        convention: AzimuthConvention,
    ) -> Result<Ubo2014File, BtfError> {
        let deg = |(t, ph): (f32, f32)| (t.to_degrees(), ph.to_degrees());
        let lights = DirectionSet::from_degrees(p.lights.iter().copied().map(deg));
        let views = DirectionSet::from_degrees(p.views.iter().copied().map(deg));
        let (nl, nv) = (lights.len(), views.len());
        let angular_rows = nl * nv;
        let spatial_rows = p.width as usize * p.height as usize;
        let mut k = [0usize; 3];
        let factors = match p.layout {
            Layout::Dfmf => {
                for (c, f) in p.factors.iter().enumerate() {
                    k[c] = f.components;
                }
                let kp = padded(*k.iter().max().unwrap_or(&1));
                let mut angular = Side::zeros(angular_rows, kp, false);
                let mut spatial = Side::zeros(spatial_rows, kp, false);
                for (c, f) in p.factors.iter().enumerate() {
                    // Either matrix may be the angular one (both layouts of U).
                    let (a, s) = if f.rows == angular_rows && f.cols == spatial_rows {
                        (&f.u, &f.sxv)
                    } else {
                        (&f.sxv, &f.u)
                    };
                    scatter(&mut angular, a, f.components, angular_rows, |r| (r, c));
                    scatter(&mut spatial, s, f.components, spatial_rows, |r| (r, c));
                }
                (kp, angular, spatial)
            }
            Layout::Fmf => {
                let f = &p.factors[0];
                k = [f.components; 3];
                let kp = padded(f.components);
                if f.rows == 3 * angular_rows && f.cols == spatial_rows {
                    // U: row c + 3·(l + nL·v); S·Vᵀ shared by the channels.
                    let mut angular = Side::zeros(angular_rows, kp, false);
                    let mut spatial = Side::zeros(spatial_rows, kp, true);
                    scatter(&mut angular, &f.u, f.components, f.rows, |r| (r / 3, r % 3));
                    scatter(&mut spatial, &f.sxv, f.components, f.cols, |r| (r, 0));
                    (kp, angular, spatial)
                } else {
                    // U: row c + 3·(x + W·y); S·Vᵀ (angular) shared.
                    let mut angular = Side::zeros(angular_rows, kp, true);
                    let mut spatial = Side::zeros(spatial_rows, kp, false);
                    scatter(&mut spatial, &f.u, f.components, f.rows, |r| (r / 3, r % 3));
                    scatter(&mut angular, &f.sxv, f.components, f.cols, |r| (r, 0));
                    (kp, angular, spatial)
                }
            }
        };
        let (kp, angular, spatial) = factors;
        let cos_light = (!p.meta.cosine_flag)
            .then(|| lights.directions().iter().map(|d| d.z.max(0.0)).collect());
        let scalar_sizes = p.factors.iter().map(|f| f.scalar_size).collect();
        let kernels = Kernels::select(kp, &angular, &spatial);
        let mut factors = Factors {
            k,
            kp,
            angular,
            spatial,
            model: p.color_model,
            cos_light,
            lights: nl,
            width: p.width,
            height: p.height,
            kernels,
        };
        // A file stored as half (Bonn's, `compress`'s) is held as half where the CPU reads it.
        factors.pack_half();
        Ok(Ubo2014File {
            path: path.to_path_buf(),
            signature: p.signature,
            layout: p.layout,
            meta: p.meta,
            lights,
            views,
            width: p.width,
            height: p.height,
            rotations: p.rotations.len(),
            scalar_sizes,
            height_map: p.height_map,
            trailing_bytes: p.trailing_bytes,
            convention,
            factors: Arc::new(factors),
            size_on_disk,
        })
    }

    /// The factors, for evaluation.
    pub fn factors(&self) -> &Arc<Factors> {
        &self.factors
    }

    /// The file's signature, e.g. `!DFMF08FCR`.
    pub fn signature(&self) -> &'static str {
        self.signature
    }

    /// DFMF or FMF.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The header's meta data.
    pub fn meta(&self) -> &MetaData {
        &self.meta
    }

    /// Rotation matrices in the header (counted; btf-trace does not use them).
    pub fn rotation_count(&self) -> usize {
        self.rotations
    }

    /// Bytes per stored scalar, per factor block (2 = half, 4 = float, 8 = double).
    pub fn scalar_sizes(&self) -> &[u8] {
        &self.scalar_sizes
    }

    /// FMF height map size, when the file has one (skipped).
    pub fn height_map(&self) -> Option<(u32, u32)> {
        self.height_map
    }

    /// Bytes after the last factor matrix (ignored, as btflib ignores them).
    pub fn trailing_bytes(&self) -> u64 {
        self.trailing_bytes
    }
}

/// Copies a stored row-major matrix (`rows` × `k`) into a hot-loop side: stored row r goes to
/// (side row, channel) = `to(r)`.
fn scatter(
    side: &mut Side,
    m: &[f32],
    k: usize,
    rows: usize,
    to: impl Fn(usize) -> (usize, usize),
) {
    for r in 0..rows {
        let (row, c) = to(r);
        let start = row * side.stride + side.offset[c];
        side.data_mut()[start..start + k].copy_from_slice(&m[r * k..(r + 1) * k]);
    }
}

/// The azimuth convention from a sidecar: `FILE.btf.json`, else `btf.json` in the same folder,
/// reading only its `"azimuth"` (Bonn's when absent).
fn sidecar_convention(path: &Path) -> Result<AzimuthConvention, BtfError> {
    let mut own = path.as_os_str().to_owned();
    own.push(".json");
    let candidates = [
        PathBuf::from(own),
        path.parent().unwrap_or(Path::new(".")).join("btf.json"),
    ];
    for c in candidates {
        if !c.is_file() {
            continue;
        }
        let text = fileio::read_text_limited(&c, "sidecar", crate::manifest::MAX_MANIFEST_BYTES)?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| BtfError::Manifest {
            path: c.clone(),
            message: e.to_string(),
        })?;
        return match v.get("azimuth") {
            Some(a) => serde_json::from_value(a.clone()).map_err(|e| BtfError::Manifest {
                path: c.clone(),
                message: format!(
                    "\"azimuth\": {e} (expected {{\"offset_deg\": 180, \"mirrored\": true}})"
                ),
            }),
            None => Ok(AzimuthConvention::BONN),
        };
    }
    Ok(AzimuthConvention::BONN)
}

impl SliceSource for Ubo2014File {
    fn lights(&self) -> &DirectionSet {
        &self.lights
    }
    fn views(&self) -> &DirectionSet {
        &self.views
    }
    fn width(&self) -> u32 {
        self.width
    }
    fn height(&self) -> u32 {
        self.height
    }
    fn encoding(&self) -> Encoding {
        Encoding::Linear
    }
    fn convention(&self) -> AzimuthConvention {
        self.convention
    }
    fn sample_kind(&self) -> SampleKind {
        SampleKind::F32
    }
    /// Expands slice (light, view) from the factors (for previews, `--smooth`, `roll`).
    fn decode(&self, light: u32, view: u32) -> Result<Slice, BtfError> {
        if light as usize >= self.lights.len() || view as usize >= self.views.len() {
            return Err(BtfError::SliceIndex {
                light,
                view,
                lights: self.lights.len() as u32,
                views: self.views.len() as u32,
            });
        }
        Slice::new(
            self.width,
            self.height,
            SliceData::F32(self.factors.slice(light, view)),
            Encoding::Linear,
        )
    }
    fn format_name(&self) -> String {
        let layout = match self.layout {
            Layout::Dfmf => "DFMF",
            Layout::Fmf => "FMF",
        };
        format!("UBO2014 {layout} file ({})", self.signature)
    }
    fn root(&self) -> &Path {
        &self.path
    }
    fn size_on_disk(&self) -> u64 {
        self.size_on_disk
    }
    fn mean_table_hint(&self) -> Option<Vec<Vec3>> {
        Some(self.factors.mean_table(self.views.len()))
    }
    fn slice_path(&self, _light: u32, _view: u32) -> Option<PathBuf> {
        Some(self.path.clone())
    }
}
