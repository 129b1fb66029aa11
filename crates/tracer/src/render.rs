//! The render driver: camera selection, tiles rendered in parallel with rayon, statistics.

use crate::accel::Accel;
use crate::camera::{Camera, CameraDesc};
use crate::env::Environment;
use crate::error::{Result, TracerError};
use crate::film::Film;
use crate::integrator::{Integrator, RayCounters};
use crate::light::AreaLights;
use crate::sampler::Sampler;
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
    /// The image.
    pub film: Film,
    /// Measurements.
    pub stats: RenderStats,
    /// The camera used (its name, or "auto").
    pub camera: CameraDesc,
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
    if settings.width == 0 || settings.height == 0 {
        return Err(TracerError::Settings(
            "image size must be at least 1×1 (check --width/--height)".into(),
        ));
    }
    if settings.spp == 0 {
        return Err(TracerError::Settings("--spp must be at least 1".into()));
    }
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
        let accel = Accel::from_scene(scene);
        let area_lights = AreaLights::new(scene);
        let setup_time = t0.elapsed();
        let camera = Camera::new(&desc, settings.width, settings.height);
        let integrator = Integrator {
            scene,
            accel: &accel,
            area_lights: &area_lights,
            env: &settings.environment,
            max_depth: settings.max_depth,
        };
        let (w, h, ts) = (settings.width, settings.height, settings.tile_size.max(1));
        let tiles: Vec<(u32, u32)> = (0..h.div_ceil(ts))
            .flat_map(|ty| (0..w.div_ceil(ts)).map(move |tx| (tx * ts, ty * ts)))
            .collect();
        let total = w as u64 * h as u64 * settings.spp as u64;
        let done = AtomicU64::new(0);
        let t1 = Instant::now();
        let results: Vec<(u32, u32, u32, u32, Vec<Vec3>, RayCounters)> = tiles
            .par_iter()
            .map(|&(x0, y0)| {
                let x1 = (x0 + ts).min(w);
                let y1 = (y0 + ts).min(h);
                let mut counters = RayCounters::default();
                let mut px = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
                for y in y0..y1 {
                    for x in x0..x1 {
                        let pixel = y as u64 * w as u64 + x as u64;
                        let mut sum = Vec3::ZERO;
                        for s in 0..settings.spp {
                            let mut sampler = Sampler::new(settings.seed, pixel, s as u64);
                            let j = sampler.next_2d();
                            let film =
                                Vec2::new((x as f32 + j.x) / w as f32, (y as f32 + j.y) / h as f32);
                            let (o, d) = camera.ray(film);
                            sum += integrator.li(o, d, &mut sampler, &mut counters);
                        }
                        px.push(sum / settings.spp as f32);
                    }
                }
                let n = (x1 - x0) as u64 * (y1 - y0) as u64 * settings.spp as u64;
                let so_far = done.fetch_add(n, Ordering::Relaxed) + n;
                progress(so_far, total);
                (x0, y0, x1, y1, px, counters)
            })
            .collect();
        let render_time = t1.elapsed();
        let mut film = Film::new(w, h);
        let mut stats = RenderStats {
            setup_time,
            render_time,
            samples: total,
            threads,
            ..RenderStats::default()
        };
        for (x0, y0, x1, y1, px, c) in results {
            let mut it = px.into_iter();
            for y in y0..y1 {
                for x in x0..x1 {
                    film.set(x, y, it.next().unwrap_or(Vec3::ZERO));
                }
            }
            stats.closest_rays += c.closest;
            stats.shadow_rays += c.shadow;
        }
        Ok(Rendered {
            film,
            stats,
            camera: desc,
        })
    })
}
