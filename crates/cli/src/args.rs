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

/// Subcommands. `info DIR`, `roll DIR` and `synth OUT_DIR` land here, each in its own file.
#[derive(Debug, Subcommand)]
pub enum Command {}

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
}
