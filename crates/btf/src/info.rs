//! `btf-trace info DIR`: what a dataset holds, without decoding slices.

use crate::BtfError;
use crate::convention::AzimuthConvention;
use crate::dataset::{self, SliceSource};
use crate::directions::DirectionSet;
use crate::slice::{Encoding, SampleKind};
use crate::ubo2014::{ColorModel, Ubo2014File};
use std::fmt;
use std::path::{Path, PathBuf};

/// A summary of a dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetInfo {
    /// The dataset folder.
    pub root: PathBuf,
    /// Reader format name.
    pub format: String,
    /// Light directions.
    pub lights: DirectionSet,
    /// View directions.
    pub views: DirectionSet,
    /// Slice width in texels.
    pub width: u32,
    /// Slice height in texels.
    pub height: u32,
    /// Channel encoding.
    pub encoding: Encoding,
    /// Azimuth convention.
    pub convention: AzimuthConvention,
    /// Stored sample type.
    pub sample_kind: SampleKind,
    /// Number of slices.
    pub slices: usize,
    /// Bytes of the dataset's files.
    pub size_on_disk: u64,
    /// Bytes of one decoded slice.
    pub slice_bytes: usize,
    /// Bytes of all slices decoded.
    pub decoded_bytes: u64,
    /// What a factored file (Bonn `.btf`) holds; `None` for folders of slices.
    pub factored: Option<FactoredInfo>,
}

/// The factorisation of a Bonn `.btf` file, as `info` reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct FactoredInfo {
    /// The file's signature, e.g. `!DFMF08FCR`.
    pub signature: String,
    /// Components K per colour channel.
    pub components: [usize; 3],
    /// The colour model.
    pub color_model: ColorModel,
    /// Whether cos θ_l is in the data (flag 1) or multiplied in by btf-trace (flag 0).
    pub cosine_flag: bool,
    /// Meta data version.
    pub meta_version: u32,
    /// Bytes per stored scalar, per factor block.
    pub scalar_sizes: Vec<u8>,
    /// Rotation matrices in the header.
    pub rotations: usize,
    /// Bytes of the resident factors (padded for the hot loop), as held.
    pub factor_bytes: usize,
    /// Whether the angular and the spatial factors are held as IEEE halves (else f32):
    /// [`crate::Factors::half_sides`].
    pub factor_halves: [bool; 2],
    /// The header's measurement setup text.
    pub measurement_setup: String,
    /// Pixels per millimetre.
    pub ppmm: f32,
    /// Bytes after the last matrix (ignored).
    pub trailing_bytes: u64,
}

/// Opens the dataset at `dir` (headers only) and summarises it.
pub fn describe(dir: &Path) -> Result<DatasetInfo, BtfError> {
    if std::fs::metadata(dir).is_ok_and(|m| m.is_file()) {
        let f = Ubo2014File::open(dir)?;
        let mut info = DatasetInfo::of(&f);
        let fac = f.factors();
        info.factored = Some(FactoredInfo {
            signature: f.signature().to_string(),
            components: fac.components(),
            color_model: fac.color_model(),
            cosine_flag: f.meta().cosine_flag,
            meta_version: f.meta().version,
            scalar_sizes: f.scalar_sizes().to_vec(),
            rotations: f.rotation_count(),
            factor_bytes: fac.bytes(),
            factor_halves: fac.half_sides(),
            measurement_setup: f.meta().measurement_setup.clone(),
            ppmm: f.meta().ppmm,
            trailing_bytes: f.trailing_bytes(),
        });
        return Ok(info);
    }
    let s = dataset::open(dir)?;
    Ok(DatasetInfo::of(s.as_ref()))
}

impl DatasetInfo {
    /// The summary of an open source.
    pub fn of(s: &dyn SliceSource) -> DatasetInfo {
        DatasetInfo {
            root: s.root().to_path_buf(),
            format: s.format_name(),
            lights: s.lights().clone(),
            views: s.views().clone(),
            width: s.width(),
            height: s.height(),
            encoding: s.encoding(),
            convention: s.convention(),
            sample_kind: s.sample_kind(),
            slices: s.slice_count(),
            size_on_disk: s.size_on_disk(),
            slice_bytes: s.slice_bytes(),
            decoded_bytes: s.slice_bytes() as u64 * s.slice_count() as u64,
            factored: None,
        }
    }
}

/// Bytes with a binary unit.
pub fn human_bytes(b: u64) -> String {
    const U: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b as f64;
    let mut i = 0;
    while v >= 1024.0 && i + 1 < U.len() {
        v /= 1024.0;
        i += 1;
    }
    if i == 0 {
        format!("{b} B")
    } else {
        format!("{v:.1} {}", U[i])
    }
}

fn fmt_deg(v: f32) -> String {
    if v.fract() == 0.0 {
        format!("{}", v as i64)
    } else {
        format!("{v:.2}")
    }
}

fn write_set(f: &mut fmt::Formatter<'_>, set: &DirectionSet) -> fmt::Result {
    let rings = set.ring_summary();
    writeln!(f, "{} directions in {} ring(s):", set.len(), rings.len())?;
    for (t, phis) in rings {
        let steps: Vec<f32> = phis.windows(2).map(|w| w[1] - w[0]).collect();
        let even = !steps.is_empty() && steps.iter().all(|s| (s - steps[0]).abs() < 1e-3);
        let list = if even {
            format!(
                "{}..{} step {}",
                fmt_deg(phis[0]),
                fmt_deg(phis[phis.len() - 1]),
                fmt_deg(steps[0])
            )
        } else {
            phis.iter()
                .map(|p| fmt_deg(*p))
                .collect::<Vec<_>>()
                .join(", ")
        };
        writeln!(
            f,
            "    θ {:>5}°: {:>3} azimuth(s) φ = {list}",
            fmt_deg(t),
            phis.len()
        )?;
    }
    Ok(())
}

impl fmt::Display for DatasetInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "dataset   {} ({})", self.root.display(), self.format)?;
        writeln!(
            f,
            "slices    {} ({} lights × {} views), {}×{} texels, RGB {}, encoding {}",
            self.slices,
            self.lights.len(),
            self.views.len(),
            self.width,
            self.height,
            self.sample_kind,
            self.encoding
        )?;
        let c = self.convention;
        let name = if c == AzimuthConvention::BONN {
            "Bonn: φ = atan2(s_v, −s_u), 0° toward the image's left edge, 90° toward its bottom"
                .to_string()
        } else if c == AzimuthConvention::GEOMETRIC {
            "geometric: φ = atan2(s_v, s_u), 0° toward the right edge, 90° toward the bottom"
                .to_string()
        } else {
            format!("offset {}°, mirrored {}", c.offset_deg, c.mirrored)
        };
        writeln!(f, "azimuth   {name}")?;
        write!(f, "lights    ")?;
        write_set(f, &self.lights)?;
        write!(f, "views     ")?;
        if self.views == self.lights {
            writeln!(f, "the same {} directions as the lights", self.views.len())?;
        } else {
            write_set(f, &self.views)?;
        }
        writeln!(f, "on disk   {}", human_bytes(self.size_on_disk))?;
        if let Some(x) = &self.factored {
            let sizes: Vec<&str> = x
                .scalar_sizes
                .iter()
                .map(|s| match s {
                    2 => "half",
                    4 => "float",
                    _ => "double",
                })
                .collect();
            writeln!(
                f,
                "factors   K = {} / {} / {} (per channel), colour model {} ({}), stored as {}",
                x.components[0],
                x.components[1],
                x.components[2],
                x.color_model.code(),
                x.color_model.name(),
                sizes.join("/")
            )?;
            writeln!(
                f,
                "cosine    flag {}: {}",
                x.cosine_flag as u32,
                if x.cosine_flag {
                    "cos θ_l is in the data (used as it is)"
                } else {
                    "cos θ_l is not in the data (btf-trace multiplies it in)"
                }
            )?;
            writeln!(
                f,
                "header    {}, meta data version {}, {} rotation(s), {:.3} px/mm{}{}",
                x.signature,
                x.meta_version,
                x.rotations,
                x.ppmm,
                if x.measurement_setup.is_empty() {
                    String::new()
                } else {
                    format!(", setup \"{}\"", x.measurement_setup)
                },
                if x.trailing_bytes > 0 {
                    format!(", {} trailing bytes ignored", x.trailing_bytes)
                } else {
                    String::new()
                }
            )?;
            return write!(
                f,
                "memory    {} of factors (angular/spatial held as {}/{}), resident while rendering; \
                 --btf-cache does not apply (slices are never expanded; decoded they would be {})",
                human_bytes(x.factor_bytes as u64),
                ["f32", "half"][x.factor_halves[0] as usize],
                ["f32", "half"][x.factor_halves[1] as usize],
                human_bytes(self.decoded_bytes)
            );
        }
        write!(
            f,
            "decoded   {} ({} per slice; the smallest cache, 9 slices, is {} bytes)",
            human_bytes(self.decoded_bytes),
            human_bytes(self.slice_bytes as u64),
            9 * self.slice_bytes
        )
    }
}
