//! The render driver: camera selection, tiles rendered in parallel with rayon, statistics.

use crate::accel::Accel;
use crate::camera::{Camera, CameraDesc};
use crate::env::Environment;
use crate::error::{Result, TracerError};
use crate::film::Film;
use crate::integrator::{Integrator, RayCounters};
use crate::light_sampler::LightSampler;
use crate::part::Crop;
use crate::sampler::{SamplerKind, SamplerSetup};
use crate::scene::Scene;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Which camera to render through.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum CameraSelect {
    /// The file's first camera, or automatic framing when it has none.
    #[default]
    Default,
    /// The camera with this index (file order).
    Index(usize),
    /// The camera with this name.
    Name(String),
    /// Frame the scene's bounds automatically even if the file has cameras.
    Auto,
}

impl CameraSelect {
    /// Parses `--camera`: a non-negative integer is an index, `auto` frames the bounds, anything
    /// else is a name.
    pub fn parse(s: &str) -> CameraSelect {
        if let Ok(i) = s.parse::<usize>() {
            CameraSelect::Index(i)
        } else if s == "auto" {
            CameraSelect::Auto
        } else {
            CameraSelect::Name(s.to_string())
        }
    }
}

/// Everything a render needs besides the scene.
#[derive(Clone, Debug)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of every random number of the render.
    pub seed: u64,
    /// Maximum scattering events per path (1 = direct lighting only).
    pub max_depth: u32,
    /// Worker threads (0 = one per core).
    pub threads: usize,
    /// Camera choice.
    pub camera: CameraSelect,
    /// Environment radiance.
    pub environment: Environment,
    /// Tile edge in pixels.
    pub tile_size: u32,
    /// Spread each pixel's samples over its square (box filter); `false` samples pixel centres,
    /// which exactness tests and AOVs need.
    pub pixel_jitter: bool,
    /// Russian roulette begins after this many scattering events.
    pub rr_depth: u32,
    /// The sampler (default: Owen-scrambled Sobol in Morton order).
    pub sampler: SamplerKind,
    /// Set from another thread (a signal handler) to stop early: the samples taken so far are
    /// kept, each pixel divided by its own count, and [`Rendered::interrupted`] is set.
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Render only this rectangle of the `width × height` image (`None`: all of it). Its pixels
    /// get exactly the samples of a full render; the film then holds just the rectangle.
    pub crop: Option<Crop>,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 640,
            height: 480,
            spp: 16,
            seed: 0,
            max_depth: 8,
            threads: 0,
            camera: CameraSelect::Default,
            environment: Environment::default(),
            tile_size: 16,
            pixel_jitter: true,
            sampler: SamplerKind::default(),
            rr_depth: crate::integrator::RR_DEPTH,
            cancel: None,
            crop: None,
        }
    }
}

/// What a render measured.
#[derive(Clone, Copy, Debug, Default)]
pub struct RenderStats {
    /// BVH build and light set-up time.
    pub setup_time: Duration,
    /// Time spent tracing.
    pub render_time: Duration,
    /// Camera samples taken.
    pub samples: u64,
    /// Closest-hit rays.
    pub closest_rays: u64,
    /// Shadow rays.
    pub shadow_rays: u64,
    /// Threads used.
    pub threads: usize,
}

impl RenderStats {
    /// All rays traced.
    pub fn rays(&self) -> u64 {
        self.closest_rays + self.shadow_rays
    }
}

/// The result of [`render`].
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The image (the crop's rectangle when [`RenderSettings::crop`] is set).
    pub film: Film,
    /// Measurements.
    pub stats: RenderStats,
    /// The camera used (its name, or "auto").
    pub camera: CameraDesc,
    /// True when [`RenderSettings::cancel`] stopped the render before all samples were taken.
    pub interrupted: bool,
    /// Samples taken per pixel of the film (row-major); all equal `spp` unless interrupted.
    pub sample_counts: Vec<u32>,
}

/// One tile's wave: its bounds (x0, y0, x1, y1), per pixel the sum and count of new samples, and
/// its ray counts.
type TileResult = (u32, u32, u32, u32, Vec<(Vec3, u32)>, RayCounters);

/// Samples per pixel of each wave: the image is refined in passes so that an interrupted render
/// is a whole, noisier picture rather than finished tiles beside black ones, while each tile still
/// takes many samples in a row (neighbouring pixels then reuse the same BTF slices).
fn waves(spp: u32) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    let (mut start, mut size) = (0u32, 1u32);
    while start < spp {
        let n = size.min(spp - start);
        out.push((start, start + n));
        start += n;
        size = (size * 2).min(64);
    }
    out
}

/// Resolves a camera choice against the scene; `aspect` is used only for automatic framing.
pub fn select_camera(scene: &Scene, select: &CameraSelect, aspect: f32) -> Result<CameraDesc> {
    let list = || {
        if scene.cameras.is_empty() {
            "the file has no cameras".to_string()
        } else {
            let names: Vec<String> = scene
                .cameras
                .iter()
                .enumerate()
                .map(|(i, c)| format!("{i} ({})", c.name.as_deref().unwrap_or("unnamed")))
                .collect();
            format!("cameras in the file: {}", names.join(", "))
        }
    };
    let auto = || match scene.bounds() {
        Some(b) => Ok(CameraDesc::frame_bounds(b, aspect)),
        None => Err(TracerError::Scene {
            path: scene.source.clone(),
            message: "the scene has no triangles to frame; add a mesh or a camera".into(),
        }),
    };
    match select {
        CameraSelect::Default => match scene.cameras.first() {
            Some(c) => Ok(c.clone()),
            None => auto(),
        },
        CameraSelect::Auto => auto(),
        CameraSelect::Index(i) => scene.cameras.get(*i).cloned().ok_or_else(|| {
            TracerError::Settings(format!(
                "{}: --camera {i}: no such camera; {}",
                scene.source.display(),
                list()
            ))
        }),
        CameraSelect::Name(n) => scene
            .cameras
            .iter()
            .find(|c| c.name.as_deref() == Some(n.as_str()))
            .cloned()
            .ok_or_else(|| {
                TracerError::Settings(format!(
                    "{}: --camera {n}: no such camera; {}",
                    scene.source.display(),
                    list()
                ))
            }),
    }
}

/// Renders `scene`. `progress(done, total)` is called from worker threads after each tile with
/// the number of camera samples finished so far and in all.
pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Rendered> {
    render_in(scene, None, settings, progress)
}

/// [`render`] with a BVH built beforehand over `scene`'s triangles (an animation sequence reuses or
/// refits one between frames, see [`crate::refit`]); `setup_time` then excludes its build.
pub fn render_with_accel(
    scene: &Scene,
    accel: &Accel,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Rendered> {
    render_in(scene, Some(accel), settings, progress)
}

fn render_in(
    scene: &Scene,
    prebuilt: Option<&Accel>,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Rendered> {
    if settings.width == 0 || settings.height == 0 {
        return Err(TracerError::Settings(
            "image size must be at least 1×1 (check --width/--height)".into(),
        ));
    }
    if settings.spp == 0 {
        return Err(TracerError::Settings("--spp must be at least 1".into()));
    }
    let crop = settings
        .crop
        .unwrap_or(Crop::full(settings.width, settings.height));
    crop.check_inside(settings.width, settings.height)
        .map_err(TracerError::Settings)?;
    let desc = select_camera(
        scene,
        &settings.camera,
        settings.width as f32 / settings.height as f32,
    )?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads)
        .build()
        .map_err(|e| {
            TracerError::Settings(format!("cannot start {} threads: {e}", settings.threads))
        })?;
    let threads = pool.current_num_threads();
    pool.install(|| {
        let t0 = Instant::now();
        let built;
        let accel = match prebuilt {
            Some(a) => a,
            None => {
                built = Accel::from_scene(scene);
                &built
            }
        };
        let lights = LightSampler::new(scene);
        let setup_time = t0.elapsed();
        let camera = Camera::new(&desc, settings.width, settings.height);
        let samplers = SamplerSetup::new(
            settings.sampler,
            settings.seed,
            settings.width,
            settings.height,
            settings.spp,
        );
        let integrator = Integrator {
            scene,
            accel,
            lights: &lights,
            env: &settings.environment,
            max_depth: settings.max_depth,
            rr_depth: settings.rr_depth,
        };
        let (w, h, ts) = (settings.width, settings.height, settings.tile_size.max(1));
        // Tiles of the crop; samples stay keyed by the full-image pixel index.
        let (cw, ch) = (crop.width(), crop.height());
        let tiles: Vec<(u32, u32)> = (0..ch.div_ceil(ts))
            .flat_map(|ty| {
                (0..cw.div_ceil(ts)).map(move |tx| (crop.x0 + tx * ts, crop.y0 + ty * ts))
            })
            .collect();
        let total = crop.area() * settings.spp as u64;
        let done = AtomicU64::new(0);
        let cancelled = || {
            settings
                .cancel
                .as_ref()
                .is_some_and(|c| c.load(Ordering::Relaxed))
        };
        let npix = crop.area() as usize;
        let mut sums = vec![Vec3::ZERO; npix];
        let mut counts = vec![0u32; npix];
        let mut stats = RenderStats {
            setup_time,
            threads,
            ..RenderStats::default()
        };
        let t1 = Instant::now();
        let mut interrupted = false;
        for (s0, s1) in waves(settings.spp) {
            if cancelled() {
                interrupted = true;
                break;
            }
            let results: Vec<TileResult> = tiles
                .par_iter()
                .map(|&(x0, y0)| {
                    let x1 = (x0 + ts).min(crop.x1);
                    let y1 = (y0 + ts).min(crop.y1);
                    let mut counters = RayCounters::default();
                    let mut px = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
                    let mut taken = 0u64;
                    for y in y0..y1 {
                        for x in x0..x1 {
                            if cancelled() {
                                px.push((Vec3::ZERO, 0));
                                continue;
                            }
                            let mut sum = Vec3::ZERO;
                            let pixel = samplers.pixel(x, y, w);
                            for s in s0..s1 {
                                let mut sampler = pixel.sampler(s);
                                let j = sampler.next_2d();
                                let j = if settings.pixel_jitter {
                                    j
                                } else {
                                    Vec2::splat(0.5)
                                };
                                let film = Vec2::new(
                                    (x as f32 + j.x) / w as f32,
                                    (y as f32 + j.y) / h as f32,
                                );
                                let (o, d) = camera.ray(film);
                                sum += integrator.li(o, d, &mut sampler, &mut counters);
                            }
                            px.push((sum, s1 - s0));
                            taken += (s1 - s0) as u64;
                        }
                    }
                    let so_far = done.fetch_add(taken, Ordering::Relaxed) + taken;
                    progress(so_far, total);
                    (x0, y0, x1, y1, px, counters)
                })
                .collect();
            for (x0, y0, x1, y1, px, c) in results {
                let mut it = px.into_iter();
                for y in y0..y1 {
                    for x in x0..x1 {
                        let i = (y - crop.y0) as usize * cw as usize + (x - crop.x0) as usize;
                        if let Some((v, n)) = it.next() {
                            sums[i] += v;
                            counts[i] += n;
                        }
                    }
                }
                stats.closest_rays += c.closest;
                stats.shadow_rays += c.shadow;
            }
            if cancelled() {
                interrupted = true;
                break;
            }
        }
        stats.render_time = t1.elapsed();
        stats.samples = counts.iter().map(|&c| c as u64).sum();
        let mut film = Film::new(cw, ch);
        for (i, (v, &n)) in sums.iter().zip(&counts).enumerate() {
            if n > 0 {
                film.pixels[i] = *v / n as f32;
            }
        }
        Ok(Rendered {
            film,
            stats,
            camera: desc,
            interrupted,
            sample_counts: counts,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::waves;

    #[test]
    fn waves_cover_every_sample_once() {
        for spp in [1u32, 2, 3, 7, 64, 100, 1000] {
            let w = waves(spp);
            assert_eq!(w.first().map(|x| x.0), Some(0));
            assert_eq!(w.last().map(|x| x.1), Some(spp));
            for pair in w.windows(2) {
                assert_eq!(pair[0].1, pair[1].0);
            }
            assert!(w.iter().all(|&(a, b)| b > a && b - a <= 64));
        }
    }
}
