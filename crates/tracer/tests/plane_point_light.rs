//! A Lambertian plane under a point light, seen by an orthographic camera from above, against
//! the closed form L(x) = ρ/π · I · h / r³ (r = distance to the light, h = its height), averaged
//! over each pixel's footprint (the film's box filter).

mod common;

use glam::Vec3;
use tracer::light::PunctualLight;
use tracer::{CameraSelect, RenderSettings};

const RHO: f32 = 0.6;
const I: f32 = 3.0;
const H: f32 = 1.5;
const LIGHT_X: f32 = 0.3;

fn radiance(x: f32, z: f32) -> f32 {
    let d = Vec3::new(LIGHT_X - x, H, -z);
    let r = d.length();
    RHO / std::f32::consts::PI * I * H / (r * r * r)
}

fn plane_scene() -> tracer::Scene {
    let mut b = common::lambert_plane_from_above("plane", RHO);
    b.add_light(PunctualLight::Point {
        position: Vec3::new(LIGHT_X, H, 0.0),
        intensity: Vec3::splat(I),
    });
    b.build()
}

/// Exact pixel averages of the closed form over the 32×32 image (16×16 midpoint rule), with the
/// spread of L over each pixel.
fn expected() -> Vec<(f32, f32, f32)> {
    let (w, h, half) = (32u32, 32u32, 2.0f32);
    let px = 2.0 * half / w as f32;
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let x0 = -half + x as f32 * px;
            let z0 = -half + y as f32 * px;
            let (mut sum, mut lo, mut hi) = (0.0f64, f32::INFINITY, 0.0f32);
            for i in 0..16 {
                for j in 0..16 {
                    let l = radiance(
                        x0 + (i as f32 + 0.5) / 16.0 * px,
                        z0 + (j as f32 + 0.5) / 16.0 * px,
                    );
                    sum += l as f64;
                    lo = lo.min(l);
                    hi = hi.max(l);
                }
            }
            out.push(((sum / 256.0) as f32, lo, hi));
        }
    }
    out
}

/// Converged: with the Sobol sampler's stratified jitter, 256 samples put every pixel within
/// 10⁻³ (relative) of its exact average.
#[test]
fn lambertian_plane_converges_within_1e_3_per_pixel() {
    let scene = plane_scene();
    let settings = RenderSettings {
        width: 32,
        height: 32,
        spp: 256,
        seed: 8,
        max_depth: 1,
        sampler: tracer::sampler::SamplerKind::ZSobol,
        ..RenderSettings::default()
    };
    let film = tracer::render(&scene, &settings, &|_, _| {}).unwrap().film;
    let mut worst = 0.0f32;
    for (i, (expect, _, _)) in expected().into_iter().enumerate() {
        worst = worst.max((film.pixels[i].x - expect).abs() / expect);
    }
    println!("256 spp, Sobol: worst relative per-pixel error {worst:.2e}");
    assert!(worst < 1e-3, "worst relative per-pixel error {worst}");
}

#[test]
fn lambertian_plane_matches_closed_form_per_pixel() {
    let scene = plane_scene();
    let (w, h, spp) = (32u32, 32u32, 16u32);
    let settings = RenderSettings {
        width: w,
        height: h,
        spp,
        seed: 3,
        max_depth: 1,
        camera: CameraSelect::Default,
        tile_size: 8,
        ..RenderSettings::default()
    };
    let film = tracer::render(&scene, &settings, &|_, _| {}).unwrap().film;
    let mut worst = 0.0f32;
    for (i, (expect, lo, hi)) in expected().into_iter().enumerate() {
        let (x, y) = (i as u32 % w, i as u32 / w);
        let got = film.get(x, y);
        // The only randomness is the jitter inside the pixel: its standard error is at most
        // (hi − lo)/√(12·spp); allow 5 of those plus float round-off.
        let tol = 5.0 * (hi - lo) / (12.0 * spp as f32).sqrt() + 2e-4 * expect;
        let err = (got.x - expect).abs();
        assert!(
            err <= tol,
            "pixel ({x},{y}): {} vs {expect} (tol {tol})",
            got.x
        );
        assert_eq!(got.x, got.y);
        worst = worst.max(err / expect);
    }
    println!("worst relative per-pixel error {worst:.2e}");
}
