//! A Lambertian plane under a point light, seen by an orthographic camera from above, against
//! the closed form L(x) = ρ/π · I · h / r³ (r = distance to the light, h = its height), averaged
//! over each pixel's footprint (the film's box filter).

use glam::{Mat4, Vec2, Vec3, Vec4};
use tracer::camera::{CameraDesc, Projection};
use tracer::light::PunctualLight;
use tracer::material::{Material, MaterialSlot};
use tracer::scene::{MeshData, SceneBuilder};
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
    let mut b = SceneBuilder::new("plane");
    let m = b.add_material(MaterialSlot {
        name: None,
        double_sided: false,
        material: Material::Lambert {
            albedo: Vec3::splat(RHO),
            emission: Vec3::ZERO,
        },
    });
    let s = 4.0;
    b.add_mesh(
        &MeshData {
            positions: vec![
                Vec3::new(-s, 0.0, -s),
                Vec3::new(s, 0.0, -s),
                Vec3::new(s, 0.0, s),
                Vec3::new(-s, 0.0, s),
            ],
            normals: vec![Vec3::Y; 4],
            uv0: vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
            indices: vec![[0, 2, 1], [0, 3, 2]],
            ..MeshData::default()
        },
        m,
    );
    b.add_light(PunctualLight::Point {
        position: Vec3::new(LIGHT_X, H, 0.0),
        intensity: Vec3::splat(I),
    });
    // Looking straight down: camera x = world x, camera up = world −z (image rows grow with z).
    let to_world = Mat4::from_cols(Vec4::X, Vec4::NEG_Z, Vec4::Y, Vec4::new(0.0, 5.0, 0.0, 1.0));
    let half = 2.0;
    b.add_camera(CameraDesc {
        name: None,
        projection: Projection::Orthographic {
            xmag: half,
            ymag: half,
        },
        to_world,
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
    let half = 2.0f32;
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
    let px = 2.0 * half / w as f32;
    let mut worst = 0.0f32;
    for y in 0..h {
        for x in 0..w {
            let x0 = -half + x as f32 * px;
            let z0 = -half + y as f32 * px;
            // Exact pixel average by a 16×16 midpoint rule, and the spread of L over the pixel.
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
            let expect = (sum / 256.0) as f32;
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
    }
    println!("worst relative per-pixel error {worst:.2e}");
}
