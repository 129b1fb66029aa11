//! `--crop` / `--tile`: which rectangle of the image a render makes, and the record
//! ([`tracer::part::PartInfo`]) its EXR file carries so that `btf-trace merge` can check parts
//! against each other and `--skip-complete` can tell a finished part.

use crate::args::RenderArgs;
use anyhow::{Result, bail};
use std::path::Path;
use tracer::image_io::read_exr_part;
use tracer::part::{Crop, PartInfo, scene_hash};

/// The rectangle `--crop` or `--tile` asks for in a `width × height` image (the whole image when
/// neither is given).
pub fn resolve_crop(args: &RenderArgs, width: u32, height: u32) -> Result<Crop> {
    let crop = match (args.crop, args.tile) {
        (Some(c), _) => {
            c.check_inside(width, height).map_err(anyhow::Error::msg)?;
            c
        }
        (None, Some((i, n))) => Crop::tile(i, n, width, height).map_err(anyhow::Error::msg)?,
        (None, None) => Crop::full(width, height),
    };
    if crop != Crop::full(width, height) && args.aov.is_some() {
        bail!("--aov renders whole images; drop --crop/--tile");
    }
    Ok(crop)
}

/// An optional flag's value, `default` when not given (a material's extras may set it, and the
/// scene's hash covers those).
fn opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or_else(|| "default".to_string(), |v| v.to_string())
}

/// One canonical line of every option that changes pixels (not threads, output or crop), in a
/// fixed order: parts of one image have equal lines.
pub fn settings_line(args: &RenderArgs, height: u32) -> String {
    let btf: Vec<String> = args
        .btf
        .iter()
        .map(|a| match &a.material {
            Some(m) => format!("{m}={}", a.dir.display()),
            None => a.dir.display().to_string(),
        })
        .collect();
    format!(
        "width={} height={height} spp={} seed={} max-depth={} camera={} env={} btf=[{}] \
         btf-cache={} btf-tiles={} btf-tile-size={} btf-size={} btf-interp={:?} btf-filter={:?} \
         btf-indirect={:?} preview={} smooth={} aov={:?} pixel-jitter={} sampler={:?} fps={} animation={}",
        args.width,
        args.spp,
        args.seed,
        args.max_depth,
        args.camera.as_deref().unwrap_or("default"),
        args.env.as_deref().unwrap_or("default"),
        btf.join(","),
        opt(args.btf_cache),
        opt(args.btf_tiles),
        opt(args.btf_tile_size),
        args.btf_size
            .map_or("default".to_string(), |(w, h)| format!("{w}x{h}")),
        args.btf_interp,
        args.btf_filter,
        args.btf_indirect,
        args.preview,
        args.smooth,
        args.aov,
        !args.no_pixel_jitter,
        args.sampler,
        args.fps,
        args.animation.as_deref().unwrap_or("all"),
    )
}

/// The record of a render of `scene` (complete until the render says otherwise).
pub fn part_info(
    args: &RenderArgs,
    scene: &Path,
    height: u32,
    crop: Crop,
    frame: Option<i64>,
) -> Result<PartInfo> {
    let env_file = args
        .env
        .as_deref()
        .filter(|e| e.to_ascii_lowercase().ends_with(".exr"))
        .map(Path::new);
    let extra: Vec<&Path> = env_file.into_iter().collect();
    let hash = scene_hash(scene, &extra).map_err(|e| {
        anyhow::anyhow!("{}: cannot read the scene to hash it: {e}", scene.display())
    })?;
    Ok(PartInfo {
        scene_hash: hash,
        settings: settings_line(args, height),
        frame,
        full: (args.width, height),
        crop,
        complete: true,
    })
}

/// True when `output` already holds the complete render `want` describes (same scene, settings,
/// frame, size and crop): a re-run farm task then has nothing to do.
pub fn already_complete(output: &Path, want: &PartInfo) -> bool {
    match read_exr_part(output) {
        Ok((have, _)) => have == *want,
        Err(_) => false,
    }
}
