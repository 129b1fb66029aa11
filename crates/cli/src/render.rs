//! The render command: load, render with a progress bar, write, summarise.

use crate::args::{
    AovArg, BvhUpdateArg, FilterArg, IndirectArg, InterpArg, RenderArgs, SamplerArg,
};
use crate::frames::{frame_path, sequence_pattern};
use crate::memory::{MemoryEstimate, available_bytes, human_bytes};
use crate::progress::{Progress, json_line};
use anyhow::{Context, Result, bail};
use btf::Interpolation;
use glam::Vec3;
use serde_json::json;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tracer::accel::Accel;
use tracer::animation::AnimationSelect;
use tracer::aov::{Aov, render_aov};
use tracer::btf_assign::{BtfSettings, assign_btfs, total_budget};
use tracer::btf_material::{BtfFilter, BtfIndirect, BtfMode};
use tracer::btf_params::BtfParams;
use tracer::btf_tiles::{TileOptions, TileOrigin};
use tracer::env::{Environment, LatLongMap};
use tracer::image_io::{OutputFormat, write_image, write_image_part};
use tracer::pose::{PoseChange, PoseState};
use tracer::refit::RefitAccel;
use tracer::render::select_camera;
use tracer::{CameraSelect, RenderSettings, Scene};

/// Parses `--env`: `R,G,B`, a single grey value, or a `.exr` lat-long map.
pub fn parse_env(s: &str) -> Result<Environment> {
    let lower = s.to_ascii_lowercase();
    if lower.ends_with(".exr") {
        // The error names the file (and the field: "environment map").
        let map = LatLongMap::from_exr(Path::new(s))?;
        return Ok(Environment::LatLong(Box::new(map)));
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

/// Checks that the output can be written before any time is spent: its folder exists and is a
/// folder, and the path is not itself a folder.
fn check_output(path: &Path) -> Result<()> {
    OutputFormat::from_path(path)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    if !dir.is_dir() {
        bail!(
            "{}: the output folder {} does not exist; create it or choose another -o path",
            path.display(),
            dir.display()
        );
    }
    if path.is_dir() {
        bail!(
            "{}: is a folder; give an image file name such as render.exr",
            path.display()
        );
    }
    let meta = std::fs::metadata(&dir)
        .with_context(|| format!("{}: cannot inspect the output folder", dir.display()))?;
    if meta.permissions().readonly() {
        bail!(
            "{}: the output folder is read-only; choose a writable -o path",
            dir.display()
        );
    }
    tracer::image_io::check_writable(path)?;
    Ok(())
}

/// Refuses an output path that is one of the render's inputs (the same file by device and
/// inode, whatever the spelling): writing it would replace the input with the render.
fn check_not_input<'a>(
    output: &Path,
    inputs: impl IntoIterator<Item = (&'a Path, &'a str)>,
) -> Result<()> {
    for (input, what) in inputs {
        if fileio::same_file(output, input) {
            bail!(
                "-o {}: is the {what} {}; the render would overwrite it: choose another output name",
                output.display(),
                input.display()
            );
        }
    }
    Ok(())
}

/// Files a render writes for the image `path`: the image, or one image per AOV panel.
fn outputs(args: &RenderArgs, path: &Path) -> Vec<std::path::PathBuf> {
    match args.aov {
        Some(AovArg::Angles) => ["theta_i", "phi_i", "theta_v", "phi_v"]
            .iter()
            .map(|s| with_suffix(path, s))
            .collect(),
        _ => vec![path.to_path_buf()],
    }
}

/// The most worker threads: more than a few per core only adds start-up time (100000 threads
/// took up to 50 s to create), and the image does not depend on the count.
const MAX_THREADS: usize = 1024;

/// Appends `_suffix` to the file stem: `out.png` → `out_theta_i.png`.
fn with_suffix(path: &Path, suffix: &str) -> std::path::PathBuf {
    if suffix.is_empty() {
        return path.to_path_buf();
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{stem}_{suffix}.{ext}"))
}

/// Runs `btf-trace SCENE [options]`.
pub fn run(args: RenderArgs) -> Result<()> {
    let Some(scene_path) = args.scene.as_deref() else {
        bail!("no scene given: btf-trace SCENE.gltf|.glb [options] (see --help)");
    };
    // The frames to render: `None` is the rest pose (no --frame/--frames).
    let frames: Vec<Option<i32>> = match (args.frame, args.frames) {
        (Some(f), _) => vec![Some(f)],
        (None, Some(r)) => r.frames().map(Some).collect(),
        (None, None) => vec![None],
    };
    let output_pattern = if frames.len() > 1 {
        sequence_pattern(&args.output)
    } else {
        args.output.clone()
    };
    let output_of = |frame: Option<i32>| match frame {
        Some(f) => frame_path(&output_pattern, f),
        None => output_pattern.clone(),
    };
    if args.animation.is_some() && frames == [None] {
        bail!("--animation picks what --frame F or --frames A..B play; give one of them");
    }
    // Ctrl-C from the start: during setup (loading, BVH, tile analysis) it stops before any
    // sample and writes nothing, leaving an earlier output as it was; while rendering it stops
    // and writes the image so far. A second Ctrl-C exits at once, removing any half-written
    // temporary file (the destination is only ever replaced by a rename).
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        // A second handler cannot be installed (tests call run twice in one process): ignore that.
        let _ = ctrlc::set_handler(move || {
            if c.swap(true, Ordering::SeqCst) {
                fileio::remove_temporaries();
                std::process::exit(130);
            }
        });
    }
    let interrupted_in_setup = |what: &str| -> Result<()> {
        if cancel.load(Ordering::SeqCst) {
            bail!(
                "interrupted while {what}, before any sample: nothing was written ({} is as it was)",
                output_of(frames[0]).display()
            );
        }
        Ok(())
    };
    // Every file this run writes (each frame, each AOV panel).
    let all_outputs: Vec<std::path::PathBuf> = frames
        .iter()
        .flat_map(|&f| outputs(&args, &output_of(f)))
        .collect();
    // Check the output and options before spending time on loading and rendering.
    for out in all_outputs.iter().take(8) {
        check_output(out)?;
    }
    if args.threads > MAX_THREADS {
        bail!(
            "--threads {}: at most {MAX_THREADS} (0 = one per core: {}); the image is the same at any count",
            args.threads,
            std::thread::available_parallelism().map_or(1, |n| n.get())
        );
    }
    for out in &all_outputs {
        check_not_input(out, [(scene_path, "scene")])?;
        if let Some(e) = args.env.as_deref()
            && e.to_ascii_lowercase().ends_with(".exr")
        {
            check_not_input(out, [(Path::new(e), "--env map")])?;
        }
    }
    if args.spp > MAX_SPP {
        bail!(
            "--spp {}: more than {MAX_SPP} samples per pixel is not a render that ends; use fewer",
            args.spp
        );
    }
    let env = match args.env.as_deref() {
        Some(s) => Some(parse_env(s)?),
        None => None,
    };
    let mut scene = tracer::loader::load_gltf(scene_path)?;
    interrupted_in_setup("loading the scene")?;
    for out in &all_outputs {
        check_not_input(
            out,
            scene
                .input_files
                .iter()
                .map(|(p, _)| (p.as_path(), "scene's file")),
        )?;
    }
    for w in &scene.warnings {
        eprintln!("warning: {}: {w}", scene_path.display());
    }
    let rig = scene.rig.clone();
    let animations = match &rig {
        Some(rig) => AnimationSelect::parse_opt(args.animation.as_deref())
            .resolve(&rig.animations, scene_path)?,
        None => {
            if let Some(a) = &args.animation {
                bail!(
                    "--animation {a}: {} has no animations",
                    scene_path.display()
                );
            }
            Vec::new()
        }
    };
    let mut pose_state = rig.as_ref().map(|r| PoseState::rest(r));
    match (&rig, frames[0]) {
        (Some(r), None) => eprintln!(
            "note: {} has {} animation(s); rendering its rest pose (give --frame F or --frames A..B to animate)",
            scene_path.display(),
            r.animations.len()
        ),
        (None, Some(_)) => eprintln!(
            "note: {} has no animations: every frame shows the same scene",
            scene_path.display()
        ),
        _ => {}
    }
    // Poses the scene at a frame; what moved.
    let mut pose = |scene: &mut Scene, frame: Option<i32>| -> PoseChange {
        match (&rig, frame, pose_state.as_mut()) {
            (Some(rig), Some(f), Some(state)) => {
                rig.pose(scene, &animations, (f as f64 / args.fps) as f32, state)
            }
            _ => PoseChange::default(),
        }
    };
    pose(&mut scene, frames[0]);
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
            let h = (args.width as f64 / aspect as f64).round();
            if !(1.0..=65536.0).contains(&h) {
                bail!(
                    "camera {}: its aspect ratio {aspect} makes a {}x{h} image at --width {}; \
                     give --height (1 to 65536) or fix the camera's aspect ratio",
                    provisional.name.as_deref().unwrap_or("unnamed"),
                    args.width,
                    args.width
                );
            }
            h as u32
        }
    };

    let crop = crate::split::resolve_crop(&args, args.width, height)?;
    // EXR files record what they are (scene, settings, frame, crop), so that parts can be merged
    // and finished ones skipped.
    let info = if OutputFormat::from_path(&output_pattern)? == OutputFormat::Exr {
        Some(crate::split::part_info(
            &args, scene_path, height, crop, None,
        )?)
    } else {
        None
    };
    let info_of = |frame: Option<i32>, complete: bool| {
        info.as_ref().map(|i| tracer::part::PartInfo {
            frame: frame.map(i64::from),
            complete,
            ..i.clone()
        })
    };
    // Frames whose output already holds this complete render (--skip-complete).
    let mut skip = vec![false; frames.len()];
    if args.skip_complete {
        if info.is_none() {
            bail!("--skip-complete needs an .exr output (PNG files record nothing to compare)");
        }
        for (k, &f) in frames.iter().enumerate() {
            let want = info_of(f, true).expect("EXR output");
            skip[k] = crate::split::already_complete(&output_of(f), &want);
        }
        if skip.iter().all(|&s| s) {
            for &f in &frames {
                crate::say!(
                    "{}: already complete (crop {crop}), skipped",
                    output_of(f).display()
                );
            }
            return Ok(());
        }
    }

    let btf_settings = btf_settings(&args);
    // The memory guard: the film and the BTF caches are the parts that scale with the options.
    let estimate = MemoryEstimate {
        film: MemoryEstimate::film_bytes(crop.width(), crop.height()),
        btf_caches: if args.btf.is_empty() && scene.btf_hints.is_empty() {
            0
        } else {
            total_budget(&scene, &btf_settings)
        },
        scene: MemoryEstimate::scene_bytes(&scene),
    };
    if let Some(avail) = available_bytes()
        && estimate.total() > avail
    {
        bail!(
            "this render needs about {} (film {} for {}x{}, BTF cache {}, scene {}) but only {} is available; \
             lower --width/--height or --btf-cache",
            human_bytes(estimate.total()),
            human_bytes(estimate.film),
            args.width,
            height,
            human_bytes(estimate.btf_caches),
            human_bytes(estimate.scene),
            human_bytes(avail)
        );
    }

    if let Some(d) = &args.btf_tile_cache
        && d.exists()
        && !d.is_dir()
    {
        bail!(
            "--btf-tile-cache {}: is not a folder; give a folder for cached tile sets",
            d.display()
        );
    }
    let assigned = assign_btfs(&mut scene, &args.btf, &btf_settings)?;
    interrupted_in_setup("preparing the BTF materials")?;
    for a in &assigned {
        let src = a.material.btf.source();
        let mut files: Vec<std::path::PathBuf> = (0..src.lights().len() as u32)
            .flat_map(|l| (0..src.views().len() as u32).filter_map(move |v| src.slice_path(l, v)))
            .collect();
        files.push(src.root().join(btf::dataset::MANIFEST_NAME));
        // A Bonn .btf file is the "slice" of every direction pair: check it once.
        files.sort();
        files.dedup();
        if let TileOrigin::Cached(p) = &a.tiles {
            files.push(p.clone());
        }
        for out in &all_outputs {
            check_not_input(out, files.iter().map(|f| (f.as_path(), "BTF dataset file")))?;
        }
    }
    for a in &assigned {
        let m = &a.material;
        let tiles = match &a.tiles {
            TileOrigin::Identity => "no synthesis".to_string(),
            TileOrigin::Cached(p) => format!("tile set from {}", p.display()),
            TileOrigin::Analysed { analysis, .. } => format!(
                "tile set analysed in {:.2} s ({}×{} tiles, seam cost {:.3})",
                analysis.as_secs_f64(),
                m.tiles.tile_width(),
                m.tiles.tile_height(),
                m.tiles.report().seam_cost
            ),
        };
        eprintln!(
            "btf: {} ← {} ({}×{} sample, {} lights × {} views, texture {}×{}, {tiles}, {})",
            a.slots.join(", "),
            m.dir.display(),
            m.btf.width(),
            m.btf.height(),
            m.btf.source().lights().len(),
            m.btf.source().views().len(),
            m.size.0,
            m.size.1,
            match m.mode {
                BtfMode::Full =>
                    format!("Full, {:?} filter, {:?} at bounces", m.filter, m.indirect),
                other => format!("{other:?}"),
            },
        );
    }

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
        pixel_jitter: !args.no_pixel_jitter,
        sampler: match args.sampler {
            SamplerArg::Sobol => tracer::sampler::SamplerKind::ZSobol,
            SamplerArg::Independent => tracer::sampler::SamplerKind::Independent,
        },
        rr_depth: tracer::integrator::RR_DEPTH,
        cancel: Some(cancel.clone()),
        crop: Some(crop),
    };

    if let Some(aov) = args.aov {
        let which = match aov {
            AovArg::Angles => Aov::Angles,
            AovArg::Uv => Aov::Uv,
            AovArg::Normal => Aov::Normal,
            AovArg::Albedo => Aov::Albedo,
        };
        for (k, &frame) in frames.iter().enumerate() {
            if k > 0 {
                pose(&mut scene, frame);
            }
            for (suffix, film) in render_aov(&scene, &settings, which)? {
                let out = with_suffix(&output_of(frame), &suffix);
                write_image(&film, &out)
                    .with_context(|| format!("could not save {}", out.display()))?;
                crate::say!(
                    "{}: {:?} AOV {}x{}",
                    out.display(),
                    aov,
                    settings.width,
                    settings.height
                );
            }
        }
        return Ok(());
    }

    // One progress report over every frame's samples.
    let per_frame = crop.area() * settings.spp as u64;
    let total = per_frame * frames.len() as u64;
    let part = if crop == tracer::part::Crop::full(settings.width, settings.height) {
        String::new()
    } else {
        format!(" (crop {crop})")
    };
    let bar = Progress::start(
        args.progress,
        total,
        json!({
            "width": settings.width,
            "height": settings.height,
            "spp": settings.spp,
            "frames": frames.len(),
            "output": output_pattern.display().to_string(),
        }),
    );
    let sequence_start = Instant::now();
    let (mut pose_time, mut bvh_time) = (Duration::ZERO, Duration::ZERO);
    // A sequence keeps its BVH between frames: reused while no triangle moves, else refitted or
    // rebuilt (--bvh-update).
    let keep_bvh = frames.len() > 1 && rig.is_some();
    // `rebuild` builds every tree as a single-frame run does, so its frames equal `--frame F`
    // runs byte for byte; a refitted tree traverses in another order, and hits that tie (a ray
    // through a shared edge) may then pick the other triangle.
    let mut bvh: Option<(Option<RefitAccel>, Accel)> = None;
    for (k, &frame) in frames.iter().enumerate() {
        let change = if k > 0 {
            let t = Instant::now();
            let c = pose(&mut scene, frame);
            pose_time += t.elapsed();
            c
        } else {
            PoseChange::default()
        };
        let output = output_of(frame);
        if skip[k] {
            bar.println(&format!(
                "{}: already complete (crop {crop}), skipped",
                output.display()
            ));
            continue;
        }
        if keep_bvh {
            let t = Instant::now();
            match &mut bvh {
                None => {
                    bvh = Some(match args.bvh_update {
                        BvhUpdateArg::Refit => {
                            let (refit, accel) = RefitAccel::from_scene(&scene);
                            (Some(refit), accel)
                        }
                        BvhUpdateArg::Rebuild => (None, Accel::from_scene(&scene)),
                    })
                }
                Some((refit, accel)) if change.triangles > 0 => {
                    *accel = match refit {
                        Some(refit) => refit.refit_scene(&scene),
                        None => Accel::from_scene(&scene),
                    }
                }
                Some(_) => {}
            }
            bvh_time += t.elapsed();
        }
        if let (true, Some(f)) = (frames.len() > 1, frame) {
            bar.set_message(format!("frame {f} ({}/{}) ", k + 1, frames.len()));
        }
        let base = k as u64 * per_frame;
        let progress = |done: u64, _frame_total: u64| bar.update(base + done, total);
        let rendered = match &bvh {
            Some((_, accel)) => tracer::render_with_accel(&scene, accel, &settings, &progress)?,
            None => tracer::render(&scene, &settings, &progress)?,
        };
        if rendered.interrupted && rendered.sample_counts.iter().all(|&c| c == 0) {
            bar.finish();
            // A black image is no "image so far": keep whatever the output was.
            interrupted_in_setup("building the acceleration structure")?;
        }
        // A slice that failed to decode mid-render (a corrupt file the validation could not see)
        // makes the image wrong: say which, and keep any earlier output untouched.
        for a in &assigned {
            if let Some(e) = a.material.take_error() {
                bar.finish();
                bail!(
                    "{e} (while rendering {}; nothing was written for it)",
                    output.display()
                );
            }
        }
        let record = info_of(frame, !rendered.interrupted);
        write_image_part(&rendered.film, &output, record.as_ref())
            .with_context(|| format!("rendered, but could not save {}", output.display()))?;
        let s = &rendered.stats;
        let secs = s.render_time.as_secs_f64().max(1e-9);
        if bar.is_json() {
            let btfs: Vec<_> = assigned
                .iter()
                .map(|a| {
                    let st = a.material.btf.stats();
                    json!({
                        "dataset": a.material.dir.display().to_string(),
                        "materials": a.slots,
                        "evaluations": a.material.eval_time().1,
                        "lookups": st.lookups,
                        "hits": st.hits,
                        "misses": st.misses,
                        "bytes_decoded": st.bytes_decoded,
                        "budget": st.budget_bytes,
                    })
                })
                .collect();
            // One `done` line per frame written (a sequence's BTF counts are running totals).
            json_line(&json!({
                "event": "done",
                "output": output.display().to_string(),
                "frame": frame,
                "interrupted": rendered.interrupted,
                "seconds": secs,
                "samples": s.samples,
                "btf": btfs,
            }));
        }
        if rendered.interrupted {
            bar.finish();
            let min = rendered.sample_counts.iter().min().copied().unwrap_or(0);
            let max = rendered.sample_counts.iter().max().copied().unwrap_or(0);
            bail!(
                "interrupted after {:.1} s: wrote the image so far to {} ({min}–{max} of {} samples per pixel, each pixel averaged over its own)",
                secs,
                output.display(),
                settings.spp
            );
        }
        bar.println(&format!(
            "{}: {}x{}{part} at {} spp in {:.2} s (+{:.2} s setup, {} threads): {:.2} M samples/s, {:.2} M rays/s, camera {}",
            output.display(),
            settings.width,
            settings.height,
            settings.spp,
            secs,
            s.setup_time.as_secs_f64(),
            s.threads,
            s.samples as f64 / secs / 1e6,
            s.rays() as f64 / secs / 1e6,
            rendered.camera.name.as_deref().unwrap_or("unnamed"),
        ));
    }
    bar.finish();
    for a in &assigned {
        let (t, calls) = a.material.eval_time();
        let store = match a.material.btf.factors() {
            Some(f) => format!(
                "factors: {} resident, no cache",
                human_bytes(f.bytes() as u64)
            ),
            None => format!("cache: {}", a.material.btf.stats()),
        };
        crate::say!(
            "btf {}: {} evaluations, {:.2} s in BTF evaluation (summed over threads); {store}",
            a.material.dir.display(),
            calls,
            t.as_secs_f64(),
        );
    }
    if frames.len() > 1 {
        crate::say!(
            "{} frames in {:.2} s ({:.3} s posing, {:.3} s BVH updates by {:?}), scene and BTF data loaded once",
            frames.len(),
            sequence_start.elapsed().as_secs_f64(),
            pose_time.as_secs_f64(),
            bvh_time.as_secs_f64(),
            args.bvh_update
        );
    }
    Ok(())
}

/// The BTF settings of the command line: its flags are the overrides, the defaults are
/// [`BtfSettings::default`]'s (materials' extras sit between them).
fn btf_settings(args: &RenderArgs) -> BtfSettings {
    let defaults = BtfSettings::default();
    let overrides = BtfParams {
        tiles: args.btf_tiles,
        tile_size: args.btf_tile_size,
        cache: args.btf_cache,
        size: args.btf_size,
        interpolation: args.btf_interp.map(|i| match i {
            InterpArg::Delaunay => Interpolation::Delaunay,
            InterpArg::Nearest3 => Interpolation::Nearest3,
        }),
        filter: args.btf_filter.map(|f| match f {
            FilterArg::Auto => None,
            FilterArg::Exact => Some(BtfFilter::Exact),
            FilterArg::Stochastic => Some(BtfFilter::Stochastic),
        }),
        indirect: args.btf_indirect.map(|i| match i {
            IndirectArg::Full => BtfIndirect::Full,
            IndirectArg::Mean => BtfIndirect::Mean,
        }),
        preview: args.preview.then_some(true),
        smooth: args.smooth.then_some(true),
    };
    BtfSettings {
        cache_budget: args.btf_cache.unwrap_or(defaults.cache_budget),
        tiles: TileOptions {
            seed: args.seed,
            cache_dir: args.btf_tile_cache.clone(),
            ..defaults.tiles.clone()
        },
        overrides,
        ..defaults
    }
}

/// More samples than this cannot finish on any machine we know of.
const MAX_SPP: u32 = 1 << 20;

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
