//! Command-line parsing (DESIGN.md §8). Rendering is the default command: `btf-trace SCENE [..]`;
//! other verbs are subcommands of [`Command`] and cannot be mixed with the render options.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Top level: either a subcommand or the render arguments.
#[derive(Debug, Parser)]
#[command(
    name = "btf-trace",
    version,
    about = "Path tracer for measured BTF materials on glTF 2.0 scenes",
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
pub struct Cli {
    /// A verb other than rendering.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Rendering (the default command).
    #[command(flatten)]
    pub render: RenderArgs,
}

/// Subcommands, each in its own file.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Factor a dataset of raw slices into a Bonn DFMF `.btf` file (randomized SVD, half precision).
    Compress(crate::compress::CompressArgs),
    /// Describe a BTF dataset: directions, slice size, encoding, sizes on disk and decoded.
    Info(crate::info::InfoArgs),
    /// Run the BTF Roller analysis and write a preview of the enlarged texture.
    Roll(crate::roll::RollArgs),
    /// Measure a procedural material with a virtual gonioreflectometer (writes a UBO2003 folder).
    Synth(crate::synth::SynthArgs),
    /// Join parts rendered with --crop/--tile into the full image (checks that they belong
    /// together and cover it exactly once).
    Merge(crate::merge::MergeArgs),
    /// Render on a cluster: job scripts for a scheduler (Slurm), one task per frame × tile, and a
    /// merge job after them.
    Farm(crate::farm::FarmArgs),
}

pub use tracer::btf_params::{parse_bytes, parse_size};

/// `--btf [MATERIAL=]DIR` from the raw argument: a folder name need not be UTF-8 (clap's string
/// parsers refuse such an argument without naming it); a `MATERIAL=` prefix must be, since it
/// matches a glTF name.
#[derive(Clone, Copy, Debug)]
pub struct BtfArgParser;

impl clap::builder::TypedValueParser for BtfArgParser {
    type Value = tracer::btf_assign::BtfAssignment;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        _arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<Self::Value, clap::Error> {
        let fail = |message: String| {
            clap::Error::raw(clap::error::ErrorKind::ValueValidation, message + "\n").with_cmd(cmd)
        };
        match value.to_str() {
            Some(s) => s.parse().map_err(fail),
            None => {
                let lossy = value.to_string_lossy();
                match lossy.split_once('=') {
                    Some((name, _)) if !name.contains(['/', '\\']) => Err(fail(format!(
                        "--btf {lossy}: the material name {name:?} is not valid UTF-8; glTF names are UTF-8"
                    ))),
                    _ => Ok(tracer::btf_assign::BtfAssignment {
                        material: None,
                        dir: PathBuf::from(value),
                    }),
                }
            }
        }
    }
}

/// What `--aov` writes instead of the rendered image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AovArg {
    /// θ_i, φ_i, θ_v, φ_v in texture space as four false-colour panels (the paper's Fig. 5).
    Angles,
    /// TEXCOORD_0 as red/green (fractional part).
    Uv,
    /// Shading normal, mapped from [−1, 1] to [0, 1].
    Normal,
    /// Surface albedo (base colour, or the BTF's mean reflectance).
    Albedo,
}

/// `--sampler`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SamplerArg {
    /// Owen-scrambled Sobol points in Morton order: stratified, less noise at equal samples.
    Sobol,
    /// Independent uniform random numbers.
    Independent,
}

/// `--btf-interp`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum InterpArg {
    /// The triangle of a spherical Delaunay triangulation (continuous weights).
    Delaunay,
    /// The paper's rule: the three nearest measured directions.
    Nearest3,
}

/// `--btf-filter`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FilterArg {
    /// Exact when a dataset's share of --btf-cache holds all its slices, else stochastic.
    Auto,
    /// Every evaluation sums its 9 weighted slices (the paper's interpolation).
    Exact,
    /// Every evaluation reads one of its slices, drawn by weight: the same image in expectation,
    /// fewer slice reads, a little more noise per sample.
    Stochastic,
}

/// `--btf-indirect`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum IndirectArg {
    /// Bounced rays see the measured BTF, as camera rays do.
    Full,
    /// Bounced rays see each slice's spatial mean (no slice reads): the BTF filtered over a bounce's
    /// wide footprint.
    Mean,
}

/// `--progress`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ProgressArg {
    /// A progress bar when stderr is a terminal, nothing otherwise.
    Auto,
    /// A progress bar.
    Bar,
    /// One JSON object per line on stderr: start, progress, done (for Blender and scripts).
    Json,
    /// Nothing.
    None,
}

/// `--bvh-update`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BvhUpdateArg {
    /// Refit the first frame's BVH to the moved triangles (faster; the tree keeps the first
    /// frame's shape, and a ray through a shared edge may pick the other triangle than a
    /// single-frame run picks).
    Refit,
    /// Build the BVH anew for every frame in which geometry moved, as a single-frame run does
    /// (frames equal `--frame F` runs byte for byte).
    Rebuild,
}

/// `btf-trace SCENE [options]`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The scene: a glTF 2.0 `.gltf` (with its buffers and images) or `.glb` file.
    #[arg(value_name = "SCENE", required = true)]
    pub scene: Option<PathBuf>,
    /// Output image: `.exr` is linear float RGB, `.png` 8-bit sRGB.
    #[arg(short, long, value_name = "FILE", default_value = "render.png")]
    pub output: PathBuf,
    /// Samples per pixel.
    #[arg(long, value_name = "N", default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: u32,
    /// Image width in pixels.
    #[arg(long, value_name = "W", default_value_t = 640, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub width: u32,
    /// Image height in pixels [default: from the camera's aspect ratio, else 3/4 of the width].
    #[arg(long, value_name = "H", value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub height: Option<u32>,
    /// Seed of all random numbers: the same seed gives the same image on any thread count.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (0 = one per core).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub threads: usize,
    /// Scattering events per path; 1 = direct light only.
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub max_depth: u32,
    /// Camera by glTF name or index (`auto` frames the scene) [default: the first camera, else auto].
    #[arg(long, value_name = "NAME|INDEX")]
    pub camera: Option<String>,
    /// Environment: constant radiance `R,G,B` (or one value), or a lat-long `FILE.exr`
    /// [default: black when the scene has lights, else 1,1,1].
    #[arg(long, value_name = "R,G,B|FILE.exr")]
    pub env: Option<String>,
    /// BTF dataset for every material (`DIR`) or for the glTF material of that name
    /// (`MATERIAL=DIR`); repeatable. Materials may also name one in glTF extras {"btf": "dir"}.
    #[arg(long, value_name = "[MATERIAL=]DIR", value_parser = BtfArgParser)]
    pub btf: Vec<tracer::btf_assign::BtfAssignment>,
    /// Slice-cache budget in bytes (K/M/G suffix), shared by all BTF datasets; given, it also
    /// replaces the budgets materials set in their extras [default: 512M].
    #[arg(long = "btf-cache", value_name = "SIZE", value_parser = parse_bytes)]
    pub btf_cache: Option<u64>,
    /// Distinct toroidal source tiles for the Wang-tile enlargement; 0 = no synthesis
    /// [default: 2].
    #[arg(long = "btf-tiles", value_name = "N", value_parser = clap::value_parser!(u32).range(0..=6))]
    pub btf_tiles: Option<u32>,
    /// Tile side in texels; 0 = detect from the sample [default: 0].
    #[arg(long = "btf-tile-size", value_name = "PX")]
    pub btf_tile_size: Option<u32>,
    /// Size of the enlarged BTF texture spanning UV [0,1]², e.g. 1024x1024
    /// [default: the sample's size with --btf-tiles 0, else 4× it].
    #[arg(long = "btf-size", value_name = "WxH", value_parser = parse_size)]
    pub btf_size: Option<(u32, u32)>,
    /// Interpolation between measured directions [default: delaunay].
    #[arg(long = "btf-interp", value_enum)]
    pub btf_interp: Option<InterpArg>,
    /// How each evaluation combines the slices of its nearest measured directions
    /// [default: auto].
    #[arg(long = "btf-filter", value_enum)]
    pub btf_filter: Option<FilterArg>,
    /// What BTF surfaces reached by a bounce evaluate [default: full].
    #[arg(long = "btf-indirect", value_enum)]
    pub btf_indirect: Option<IndirectArg>,
    /// Folder for cached tile sets [default: next to each dataset, else the user cache folder].
    #[arg(long = "btf-tile-cache", value_name = "DIR")]
    pub btf_tile_cache: Option<std::path::PathBuf>,
    /// No slice loading while rendering: BTF materials show their mean colour.
    #[arg(long, conflicts_with = "smooth")]
    pub preview: bool,
    /// BTF materials as smooth textures (the slice nearest to frontal light and view), for
    /// BTF-versus-smooth comparisons.
    #[arg(long)]
    pub smooth: bool,
    /// Progress report: a bar on a terminal (`auto`), always a `bar`, `json` lines on stderr
    /// for programs (DESIGN.md §8), or `none`.
    #[arg(long, value_enum, default_value = "auto")]
    pub progress: ProgressArg,
    /// Write an arbitrary output variable instead of the rendered image.
    #[arg(long, value_enum)]
    pub aov: Option<AovArg>,
    /// Sample every pixel at its centre (no jitter): for exactness tests and AOVs.
    #[arg(long = "no-pixel-jitter")]
    pub no_pixel_jitter: bool,
    /// Render only the pixels X0..X1 × Y0..Y1 (X1, Y1 exclusive) of the full image, with the
    /// samples a full render gives them; `btf-trace merge` joins such parts.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = tracer::part::Crop::parse, conflicts_with = "tile")]
    pub crop: Option<tracer::part::Crop>,
    /// Render band I of N equal bands of rows (1-based): the N tiles cover the image exactly once.
    #[arg(long, value_name = "I/N", value_parser = tracer::part::parse_tile)]
    pub tile: Option<(u32, u32)>,
    /// Do nothing when -o already holds this complete render (same scene, settings, frame and
    /// crop): re-run farm tasks finish only what is missing.
    #[arg(long = "skip-complete")]
    pub skip_complete: bool,
    /// Where the random numbers come from. Either way a pixel's samples depend only on the seed,
    /// the pixel and the sample number (the same image at any thread count or crop).
    #[arg(long, value_enum, default_value_t = SamplerArg::Sobol)]
    pub sampler: SamplerArg,
    /// Render animation frame F, at time F / --fps seconds [default: the rest pose]. A `#` run in
    /// the output name becomes the frame number (`-o out_####.exr`).
    #[arg(
        long,
        value_name = "F",
        conflicts_with = "frames",
        allow_negative_numbers = true
    )]
    pub frame: Option<i32>,
    /// Render frames FIRST..LAST (both included), loading the scene once; each frame goes to the
    /// output name with its `#` run replaced (`out_####.exr`; without `#`, `_####` is added).
    #[arg(long, value_name = "A..B", allow_hyphen_values = true, value_parser = crate::frames::parse_frames)]
    pub frames: Option<crate::frames::FrameRange>,
    /// Frames per second: frame F shows the animation at F / fps seconds.
    #[arg(long, value_name = "N", default_value_t = 24.0, value_parser = parse_fps)]
    pub fps: f64,
    /// The glTF animation to play, by name or index [default: all of the file's animations].
    #[arg(long, value_name = "NAME|INDEX")]
    pub animation: Option<String>,
    /// How a sequence updates the BVH in frames where geometry moved (frames where only cameras
    /// and lights move reuse it as it is).
    #[arg(long = "bvh-update", value_enum, default_value = "rebuild")]
    pub bvh_update: BvhUpdateArg,
}

/// Parses `--fps`: a positive, finite number.
pub fn parse_fps(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1e6 => Ok(v),
        _ => Err(format!(
            "{s}: frames per second must be a positive number, e.g. 24 or 29.97"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_is_well_formed() {
        Cli::command().debug_assert();
    }

    #[test]
    fn render_is_the_default_command() {
        let c = Cli::try_parse_from([
            "btf-trace",
            "s.gltf",
            "--spp",
            "4",
            "-o",
            "x.exr",
            "--camera",
            "1",
        ])
        .unwrap();
        assert!(c.command.is_none());
        assert_eq!(
            c.render.scene.as_deref(),
            Some(std::path::Path::new("s.gltf"))
        );
        assert_eq!(c.render.spp, 4);
        assert_eq!(c.render.camera.as_deref(), Some("1"));
        assert!(Cli::try_parse_from(["btf-trace"]).is_err());
        assert!(Cli::try_parse_from(["btf-trace", "s.gltf", "--spp", "0"]).is_err());
    }

    #[test]
    fn btf_flags() {
        let c = Cli::try_parse_from([
            "btf-trace",
            "s.gltf",
            "--btf",
            "wood/",
            "--btf",
            "sofa=corduroy",
            "--btf-cache",
            "64M",
            "--btf-tiles",
            "0",
            "--btf-size",
            "512x256",
            "--btf-interp",
            "nearest3",
            "--smooth",
        ])
        .unwrap();
        assert_eq!(c.render.btf.len(), 2);
        assert_eq!(c.render.btf[1].material.as_deref(), Some("sofa"));
        assert_eq!(c.render.btf_cache, Some(64 << 20));
        assert_eq!(c.render.btf_size, Some((512, 256)));
        assert_eq!(c.render.btf_interp, Some(InterpArg::Nearest3));
        assert!(c.render.smooth);
        assert_eq!(c.render.btf_filter, None);
        assert_eq!(c.render.btf_indirect, None);
        assert_eq!(c.render.btf_tiles, Some(0));
        assert_eq!(c.render.progress, ProgressArg::Auto);
        let c = Cli::try_parse_from([
            "btf-trace",
            "s.gltf",
            "--btf-filter",
            "stochastic",
            "--btf-indirect",
            "mean",
        ])
        .unwrap();
        assert_eq!(c.render.btf_filter, Some(FilterArg::Stochastic));
        assert_eq!(c.render.btf_indirect, Some(IndirectArg::Mean));
        let c = Cli::try_parse_from(["btf-trace", "s.gltf", "--progress", "json"]).unwrap();
        assert_eq!(c.render.progress, ProgressArg::Json);
        assert!(Cli::try_parse_from(["btf-trace", "s.gltf", "--progress", "xml"]).is_err());
        assert!(Cli::try_parse_from(["btf-trace", "s.gltf", "--btf-filter", "fast"]).is_err());
        assert!(Cli::try_parse_from(["btf-trace", "s.gltf", "--preview", "--smooth"]).is_err());
        assert!(
            Cli::try_parse_from(["btf-trace", "info", "dir"])
                .unwrap()
                .command
                .is_some()
        );
    }

    #[test]
    fn split_flags() {
        let c = Cli::try_parse_from(["btf-trace", "s.gltf", "--crop", "1,2,30,40"]).unwrap();
        assert_eq!(c.render.crop.map(|c| (c.x0, c.y1)), Some((1, 40)));
        let c = Cli::try_parse_from(["btf-trace", "s.gltf", "--tile", "2/7", "--skip-complete"])
            .unwrap();
        assert_eq!(c.render.tile, Some((2, 7)));
        assert!(c.render.skip_complete);
        assert!(
            Cli::try_parse_from(["btf-trace", "s.gltf", "--tile", "1/2", "--crop", "0,0,1,1"])
                .is_err()
        );
        assert!(Cli::try_parse_from(["btf-trace", "s.gltf", "--tile", "3/2"]).is_err());
        let c = Cli::try_parse_from(["btf-trace", "merge", "a.exr", "b.exr", "-o", "f.exr"]);
        assert!(c.unwrap().command.is_some());
    }

    #[test]
    fn animation_flags() {
        let c = Cli::try_parse_from([
            "btf-trace",
            "s.gltf",
            "--frames",
            "1..24",
            "--fps",
            "30",
            "--animation",
            "Walk",
        ])
        .unwrap();
        assert_eq!(c.render.frames.map(|f| f.frames().count()), Some(24));
        assert_eq!(c.render.fps, 30.0);
        assert_eq!(c.render.animation.as_deref(), Some("Walk"));
        let c = Cli::try_parse_from(["btf-trace", "s.gltf", "--frame", "-5"]).unwrap();
        assert_eq!(c.render.frame, Some(-5));
        assert_eq!(c.render.fps, 24.0);
        let c = Cli::try_parse_from(["btf-trace", "s.gltf", "--frames", "-5..-1"]).unwrap();
        assert_eq!(c.render.frames.map(|f| f.first), Some(-5));
        assert!(
            Cli::try_parse_from(["btf-trace", "s.gltf", "--frame", "1", "--frames", "1..2"])
                .is_err()
        );
        assert!(Cli::try_parse_from(["btf-trace", "s.gltf", "--fps", "0"]).is_err());
        assert!(Cli::try_parse_from(["btf-trace", "s.gltf", "--fps", "nan"]).is_err());
        assert!(Cli::try_parse_from(["btf-trace", "s.gltf", "--frames", "9..1"]).is_err());
    }

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_bytes("512M").unwrap(), 512 << 20);
        assert_eq!(parse_bytes("1.5G").unwrap(), 3 << 29);
        assert_eq!(parse_bytes("100").unwrap(), 100);
        assert_eq!(parse_bytes("8k").unwrap(), 8192);
        assert!(parse_bytes("12Q").is_err());
        assert!(parse_bytes("-1M").is_err());
        assert!(parse_bytes("lots").is_err());
        assert_eq!(parse_size("1024x512").unwrap(), (1024, 512));
        assert_eq!(parse_size("256").unwrap(), (256, 256));
        assert!(parse_size("0x5").is_err());
        assert!(parse_size("axb").is_err());
    }
}
