//! `btf-trace synth OUT_DIR`: the virtual gonioreflectometer. It measures a procedural height-field
//! material under every (light, view) pair and writes the dataset in the UBO2003 layout, so the
//! whole pipeline can be tried (and tested) without a real measurement.

use anyhow::{Result, bail};
use btf::{DirectionSpec, FileKind, GonioOptions, ProceduralMaterial};
use clap::Args;
use std::path::PathBuf;

/// `btf-trace synth OUT_DIR [options]`.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Folder to write the dataset into (created; must be empty or absent).
    #[arg(value_name = "OUT_DIR")]
    pub out_dir: PathBuf,
    /// The material: fabric, corduroy or wood.
    #[arg(long, default_value = "fabric")]
    pub material: ProceduralMaterial,
    /// Slice width and height in texels.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(4..=4096))]
    pub size: u32,
    /// Directions for light and view: `bonn` (81), `coarse` (19), `frontal` (1), or rings
    /// `THETA:COUNT,...` such as `0:1,30:6,60:12`.
    #[arg(long, default_value = "bonn", value_name = "SET")]
    pub directions: String,
    /// View directions, when they differ from the light directions (same syntax).
    #[arg(long, value_name = "SET")]
    pub views: Option<String>,
    /// Slice image format: jpg, png or exr.
    #[arg(long, default_value = "jpg")]
    pub format: String,
    /// Seed of the material's random variation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stored value = exposure × B (8-bit images clip at 1).
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f32,
}

/// Parses a direction-set name or ring list.
pub fn parse_directions(s: &str) -> Result<DirectionSpec> {
    Ok(match s.trim().to_ascii_lowercase().as_str() {
        "bonn" => DirectionSpec::Bonn,
        "coarse" => DirectionSpec::coarse(),
        "frontal" => DirectionSpec::Frontal,
        rings => {
            let mut out = Vec::new();
            for ring in rings.split(',') {
                let Some((t, c)) = ring.split_once(':') else {
                    bail!("direction ring `{ring}`: write THETA:COUNT, e.g. 30:6");
                };
                let (Ok(t), Ok(c)) = (t.trim().parse::<u32>(), c.trim().parse::<u32>()) else {
                    bail!(
                        "direction ring `{ring}`: THETA and COUNT must be whole numbers, e.g. 30:6"
                    );
                };
                out.push((t, c));
            }
            DirectionSpec::Rings(out)
        }
    })
}

/// Synthesizes the dataset and prints what was written.
pub fn run(args: &SynthArgs) -> Result<()> {
    let format = match args.format.to_ascii_lowercase().as_str() {
        "jpg" | "jpeg" => FileKind::Jpeg,
        "png" => FileKind::Png,
        "exr" => FileKind::Exr,
        other => bail!("--format {other}: use jpg, png or exr"),
    };
    // The help promises an empty or absent folder: writing into a dataset would overwrite its
    // btf.json and some slices and leave the others stale.
    if let Ok(mut entries) = std::fs::read_dir(&args.out_dir)
        && let Some(Ok(first)) = entries.next()
    {
        bail!(
            "{}: the folder is not empty (it holds {}); synth writes a new dataset: give an empty or new folder",
            args.out_dir.display(),
            first.file_name().to_string_lossy()
        );
    }
    if args.out_dir.exists() && !args.out_dir.is_dir() {
        bail!(
            "{}: exists and is not a folder; give an empty or new folder",
            args.out_dir.display()
        );
    }
    let lights = parse_directions(&args.directions)?;
    let views = match &args.views {
        Some(v) => parse_directions(v)?,
        None => lights.clone(),
    };
    let opts = GonioOptions {
        material: args.material,
        size: args.size,
        lights,
        views,
        format,
        seed: args.seed,
        exposure: args.exposure,
        write_manifest: true,
    };
    let report = btf::measure(&args.out_dir, &opts)?;
    crate::say!("{report}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direction_sets_parse() {
        assert_eq!(parse_directions("bonn").unwrap(), DirectionSpec::Bonn);
        assert_eq!(parse_directions("Coarse").unwrap(), DirectionSpec::coarse());
        assert_eq!(
            parse_directions("0:1, 45:8").unwrap(),
            DirectionSpec::Rings(vec![(0, 1), (45, 8)])
        );
        assert!(parse_directions("45").is_err());
        assert!(parse_directions("a:b").is_err());
    }
}
