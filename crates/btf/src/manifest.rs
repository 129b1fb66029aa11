//! `btf.json`: our optional dataset manifest (DESIGN.md §4). When present it wins over file names.

use crate::BtfError;
use crate::convention::AzimuthConvention;
use crate::slice::Encoding;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The manifest's file name inside a dataset folder.
pub const MANIFEST_NAME: &str = "btf.json";

/// The current manifest format version.
pub const FORMAT_VERSION: u32 = 1;

/// The largest `btf.json` read: a manifest lists one short entry per slice (≈ 200 bytes), so
/// this allows hundreds of thousands of slices.
pub const MAX_MANIFEST_BYTES: u64 = 64 << 20;

/// The largest mean radiance a manifest may record: BTF values are reflectance × cos θ, a few
/// units at most; a mean beyond this is a broken file, and would overflow the images it tints.
pub const MAX_MEAN: f32 = 1e4;

/// The contents of `btf.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Format version (currently 1).
    pub format_version: u32,
    /// Slice width in texels.
    pub width: u32,
    /// Slice height in texels.
    pub height: u32,
    /// Channel encoding of integer images (`linear`, `srgb`, `gamma(g)`).
    #[serde(default)]
    pub encoding: Encoding,
    /// Azimuth convention of the angles below (default: Bonn).
    #[serde(default)]
    pub azimuth: AzimuthConvention,
    /// Physical size of the sample in millimetres (width, height), when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_size_mm: Option<[f32; 2]>,
    /// Mean linear RGB of the frontal slice, for previews without loading slices.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_color: Option<[f32; 3]>,
    /// Free text: what made the dataset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<String>,
    /// Every slice.
    pub slices: Vec<ManifestSlice>,
}

/// One slice entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestSlice {
    /// Light polar angle, degrees.
    pub theta_light: f32,
    /// Light azimuth, degrees (dataset convention).
    pub phi_light: f32,
    /// View polar angle, degrees.
    pub theta_view: f32,
    /// View azimuth, degrees (dataset convention).
    pub phi_view: f32,
    /// Image file, relative to the manifest's folder.
    pub file: String,
    /// Mean linear RGB of this slice (for importance sampling), when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean: Option<[f32; 3]>,
}

impl Manifest {
    /// Reads and checks a manifest file.
    pub fn load(path: &Path) -> Result<Manifest, BtfError> {
        let text = fileio::read_text_limited(path, "manifest", MAX_MANIFEST_BYTES)?;
        Manifest::parse(&text, path)
    }

    /// Parses and checks manifest text; `path` only names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Manifest, BtfError> {
        let m: Manifest = serde_json::from_str(text).map_err(|e| BtfError::Manifest {
            path: path.to_path_buf(),
            message: format!("{e}; see docs/architecture.md (btf::manifest) for the schema"),
        })?;
        let bad = |message: String| BtfError::Manifest {
            path: path.to_path_buf(),
            message,
        };
        if m.format_version != FORMAT_VERSION {
            return Err(bad(format!(
                "format_version {} is not supported; this build reads version {FORMAT_VERSION}",
                m.format_version
            )));
        }
        if m.width == 0 || m.height == 0 {
            return Err(bad("width and height must be positive".into()));
        }
        if m.slices.is_empty() {
            return Err(bad(
                "the slice list is empty; list every (light, view) image".into(),
            ));
        }
        for s in &m.slices {
            for (name, t) in [("theta_light", s.theta_light), ("theta_view", s.theta_view)] {
                if !(0.0..=90.0).contains(&t) {
                    return Err(bad(format!(
                        "{}: {name} = {t} is outside [0, 90] degrees",
                        s.file
                    )));
                }
            }
        }
        // serde reads a JSON number beyond f32 range (1e39) as ±inf; such a value poisons every
        // mean and angle downstream, and `save` would write it as `null`, which does not read back.
        let finite = |what: String, v: &[f32]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(bad(format!(
                    "{what} = {v:?} is beyond single-precision range; write a finite number"
                )))
            }
        };
        finite("azimuth.offset_deg".into(), &[m.azimuth.offset_deg])?;
        if let Some(v) = &m.sample_size_mm {
            finite("sample_size_mm".into(), v)?;
        }
        // A mean is shown as the material's colour (`--preview`, `--aov albedo`): a negative or
        // astronomically large one would render as negative or infinite pixels.
        let mean = |what: String, v: &[f32; 3]| {
            finite(what.clone(), v)?;
            if v.iter().all(|x| (0.0..=MAX_MEAN).contains(x)) {
                Ok(())
            } else {
                Err(bad(format!(
                    "{what} = {v:?} is not a mean radiance: each channel must lie in [0, {MAX_MEAN}]; \
                     remove the field (btf-trace then computes it) or fix it"
                )))
            }
        };
        if let Some(v) = &m.mean_color {
            mean("mean_color".into(), v)?;
        }
        for s in &m.slices {
            finite(format!("{}: phi_light", s.file), &[s.phi_light])?;
            finite(format!("{}: phi_view", s.file), &[s.phi_view])?;
            if let Some(v) = &s.mean {
                mean(format!("{}: mean", s.file), v)?;
            }
        }
        Ok(m)
    }

    /// Writes the manifest atomically and durably ([`fileio::AtomicFile`]).
    pub fn save(&self, path: &Path) -> Result<(), BtfError> {
        let text = serde_json::to_string_pretty(self).map_err(|e| BtfError::Manifest {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        fileio::write_atomic(path, text.as_bytes()).map_err(|e| BtfError::io(path, &e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_beyond_f32_range_are_refused_not_read_as_infinity() {
        // Found while fuzzing `Manifest::parse`: 1e300 was accepted as +inf and did not round-trip.
        let text = |field: &str| {
            format!(
                r#"{{"format_version": 1, "width": 2, "height": 2, {field}
                "slices": [{{"theta_light": 0, "phi_light": PL, "theta_view": 0, "phi_view": 0,
                "file": "a.png", "mean": MEAN}}]}}"#
            )
        };
        let path = Path::new("d/btf.json");
        let ok = text("")
            .replace("PL", "0")
            .replace("MEAN", "[0.5, 0.5, 0.5]");
        assert!(Manifest::parse(&ok, path).is_ok());
        for bad in [
            text("").replace("PL", "1e39").replace("MEAN", "null"),
            text("").replace("PL", "0").replace("MEAN", "[1e300, 0, 0]"),
            text(r#""mean_color": [0, -1e40, 0],"#)
                .replace("PL", "0")
                .replace("MEAN", "null"),
            text(r#""sample_size_mm": [1e39, 1],"#)
                .replace("PL", "0")
                .replace("MEAN", "null"),
            text(r#""azimuth": {"offset_deg": -1e39, "mirrored": true},"#)
                .replace("PL", "0")
                .replace("MEAN", "null"),
        ] {
            let msg = Manifest::parse(&bad, path).unwrap_err().to_string();
            assert!(
                msg.contains("d/btf.json") && msg.contains("finite"),
                "{msg}\n{bad}"
            );
        }
    }
}
