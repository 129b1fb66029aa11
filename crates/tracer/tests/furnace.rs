//! White furnace: a diffuse sphere of albedo 1 inside a constant environment reflects exactly the
//! environment's radiance, so every pixel — sphere or background — equals it.

mod common;

use glam::Vec3;
use tracer::camera::CameraDesc;
use tracer::env::Environment;
use tracer::material::{Material, MaterialSlot};
use tracer::scene::SceneBuilder;
use tracer::{CameraSelect, RenderSettings};

fn furnace(max_depth: u32, spp: u32) -> (tracer::film::Film, f32) {
    let mut b = SceneBuilder::new("furnace");
    let m = b.add_material(MaterialSlot {
        name: Some("white".into()),
        double_sided: false,
        material: Material::Lambert {
            albedo: Vec3::ONE,
            emission: Vec3::ZERO,
        },
    });
    // Flat-shaded so that shading and geometric normals agree (bent normals lose energy on purpose).
    b.add_mesh(&common::uv_sphere(Vec3::ZERO, 1.0, 24, 12), m);
    b.add_camera(CameraDesc::look_at(
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::ZERO,
        50f32.to_radians(),
    ));
    let scene = b.build();
    let le = 0.7;
    let settings = RenderSettings {
        width: 24,
        height: 24,
        spp,
        seed: 1,
        max_depth,
        threads: 0,
        camera: CameraSelect::Default,
        environment: Environment::Constant(Vec3::splat(le)),
        tile_size: 8,
        ..RenderSettings::default()
    };
    (
        tracer::render(&scene, &settings, &|_, _| {}).unwrap().film,
        le,
    )
}

#[test]
fn white_furnace_returns_the_environment() {
    let (film, le) = furnace(64, 64);
    let mean = film.mean();
    assert!(
        (mean - Vec3::splat(le)).abs().max_element() < 0.005 * le,
        "image mean {mean}"
    );
    // Per pixel: the spread of 64-sample means around the exact value is the estimator's noise
    // alone; its RMS is a few per cent, and no pixel strays by more than a quarter.
    let rms = (film.pixels.iter().map(|p| (p.x - le).powi(2)).sum::<f32>()
        / film.pixels.len() as f32)
        .sqrt();
    assert!(rms < 0.05 * le, "per-pixel RMS deviation {rms}");
    for (i, p) in film.pixels.iter().enumerate() {
        assert!(
            (*p - Vec3::splat(le)).abs().max_element() < 0.25 * le,
            "pixel {i}: {p}"
        );
    }
}

#[test]
fn white_furnace_direct_only_is_exact_for_a_convex_object() {
    // A convex sphere never sees itself: one bounce already gives the full answer.
    let (film, le) = furnace(1, 32);
    let mean = film.mean();
    assert!(
        (mean - Vec3::splat(le)).abs().max_element() < 0.01 * le,
        "image mean {mean}"
    );
}
