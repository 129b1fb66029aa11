//! `btf-trace info DIR`: what a dataset holds, without decoding slices.

use crate::BtfError;
use crate::convention::AzimuthConvention;
use crate::dataset::{self, SliceSource};
use crate::directions::DirectionSet;
use crate::slice::{Encoding, SampleKind};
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
}

/// Opens the dataset at `dir` (headers only) and summarises it.
pub fn describe(dir: &Path) -> Result<DatasetInfo, BtfError> {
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
        write!(
            f,
            "decoded   {} ({} per slice; the smallest cache, 9 slices, is {} bytes)",
            human_bytes(self.decoded_bytes),
            human_bytes(self.slice_bytes as u64),
            9 * self.slice_bytes
        )
    }
}
