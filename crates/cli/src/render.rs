//! The render command: load, render with a progress bar, write, summarise.

use crate::args::RenderArgs;
use anyhow::{Context, Result, bail};
use glam::Vec3;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::Path;
use tracer::env::{Environment, LatLongMap};
use tracer::image_io::{OutputFormat, read_exr_rgb, write_image};
use tracer::render::select_camera;
use tracer::{CameraSelect, RenderSettings, Scene};

/// Parses `--env`: `R,G,B`, a single grey value, or a `.exr` lat-long map.
pub fn parse_env(s: &str) -> Result<Environment> {
    let lower = s.to_ascii_lowercase();
    if lower.ends_with(".exr") {
        let (w, h, texels) = read_exr_rgb(Path::new(s))?;
        if w == 0 || h == 0 {
            bail!("{s}: the environment map is empty; give a lat-long EXR with at least one pixel");
        }
        return Ok(Environment::LatLong(Box::new(LatLongMap::new(
            w, h, texels,
        ))));
    }
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let values: Option<Vec<f32>> = parts.iter().map(|p| p.parse::<f32>().ok()).collect();
    match values.as_deref() {
        Some([g]) if g.is_finite() && *g >= 0.0 => Ok(Environment::Constant(Vec3::splat(*g))),
        Some([r, g, b]) if [*r, *g, *b].iter().all(|v| v.is_finite() && *v >= 0.0) => {
            Ok(Environment::Constant(Vec3::new(*r, *g, *b)))
        }
        _ => bail!(
            "--env {s}: expected non-negative radiance R,G,B (e.g. 0.5,0.5,0.5), one value, or a lat-long .exr file"
        ),
    }
}

fn scene_has_light(scene: &Scene) -> bool {
    !scene.lights.is_empty()
        || scene
            .materials
            .iter()
            .any(|m| m.emission_scale(&scene.images) != Vec3::ZERO)
}

/// Runs `btf-trace SCENE [options]`.
pub fn run(args: RenderArgs) -> Result<()> {
    let Some(scene_path) = args.scene.as_deref() else {
        bail!("no scene given: btf-trace SCENE.gltf|.glb [options] (see --help)");
    };
    // Check the output name before spending time on loading and rendering.
    OutputFormat::from_path(&args.output)?;
    let env = match args.env.as_deref() {
        Some(s) => Some(parse_env(s)?),
        None => None,
    };
    let scene = tracer::loader::load_gltf(scene_path)?;
    for w in &scene.warnings {
        eprintln!("warning: {}: {w}", scene_path.display());
    }
    let environment = match env {
        Some(e) => e,
        None if scene_has_light(&scene) => Environment::default(),
        None => {
            eprintln!(
                "note: {} has no lights; lighting it with a white environment (--env 1,1,1)",
                scene_path.display()
            );
            Environment::Constant(Vec3::ONE)
        }
    };
    let camera = args
        .camera
        .as_deref()
        .map(CameraSelect::parse)
        .unwrap_or_default();
    let height = match args.height {
        Some(h) => h,
        None => {
            let provisional = select_camera(&scene, &camera, 4.0 / 3.0)?;
            let aspect = provisional.aspect_ratio().unwrap_or(4.0 / 3.0);
            ((args.width as f32 / aspect).round() as u32).clamp(1, 65536)
        }
    };
    let settings = RenderSettings {
        width: args.width,
        height,
        spp: args.spp,
        seed: args.seed,
        max_depth: args.max_depth,
        threads: args.threads,
        camera,
        environment,
        tile_size: 16,
    };

    let bar = if std::io::stderr().is_terminal() {
        let pb =
            ProgressBar::new(settings.width as u64 * settings.height as u64 * settings.spp as u64);
        pb.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] [{wide_bar}] {percent}% ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Some(pb)
    } else {
        None
    };
    let progress = |done: u64, _total: u64| {
        if let Some(pb) = &bar {
            pb.set_position(done);
        }
    };
    let rendered = tracer::render(&scene, &settings, &progress)?;
    if let Some(pb) = &bar {
        pb.finish_and_clear();
    }
    write_image(&rendered.film, &args.output)
        .with_context(|| format!("rendered, but could not save {}", args.output.display()))?;
    let s = rendered.stats;
    let secs = s.render_time.as_secs_f64().max(1e-9);
    println!(
        "{}: {}x{} at {} spp in {:.2} s (+{:.2} s setup, {} threads): {:.2} M samples/s, {:.2} M rays/s, camera {}",
        args.output.display(),
        settings.width,
        settings.height,
        settings.spp,
        secs,
        s.setup_time.as_secs_f64(),
        s.threads,
        s.samples as f64 / secs / 1e6,
        s.rays() as f64 / secs / 1e6,
        rendered.camera.name.as_deref().unwrap_or("unnamed"),
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn env_values() {
        assert!(
            matches!(parse_env("0.5").unwrap(), Environment::Constant(c) if c == Vec3::splat(0.5))
        );
        assert!(
            matches!(parse_env("1,2,3").unwrap(), Environment::Constant(c) if c == Vec3::new(1.0, 2.0, 3.0))
        );
        assert!(parse_env("1,2").is_err());
        assert!(parse_env("-1,0,0").is_err());
        assert!(
            parse_env("missing.exr")
                .unwrap_err()
                .to_string()
                .contains("missing.exr")
        );
    }
}
