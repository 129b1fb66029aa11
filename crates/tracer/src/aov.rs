//! Arbitrary output variables: what the first camera hit sees, as false-colour images — the
//! texture-space angles of the paper's Fig. 5, UVs, normals and albedo. They show at a glance
//! whether a UV map, a texture frame or a BTF assignment is what the user meant.

use crate::accel::Accel;
use crate::camera::Camera;
use crate::error::{Result, TracerError};
use crate::film::Film;
use crate::material::Material;
use crate::render::{RenderSettings, select_camera};
use crate::scene::Scene;
use btf::AzimuthConvention;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// The variables.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aov {
    /// θ_i, φ_i, θ_v, φ_v in the texture frame (four images).
    Angles,
    /// TEXCOORD_0 (fractional part) as red and green.
    Uv,
    /// The shading normal mapped from [−1, 1] to [0, 1].
    Normal,
    /// Base colour / albedo.
    Albedo,
}

/// A hue wheel for azimuths (0 → red, 120° → green, 240° → blue).
fn hue(phi_deg: f32) -> Vec3 {
    let h = phi_deg.rem_euclid(360.0) / 60.0;
    let x = 1.0 - ((h % 2.0) - 1.0).abs();
    match h as u32 {
        0 => Vec3::new(1.0, x, 0.0),
        1 => Vec3::new(x, 1.0, 0.0),
        2 => Vec3::new(0.0, 1.0, x),
        3 => Vec3::new(0.0, x, 1.0),
        4 => Vec3::new(x, 0.0, 1.0),
        _ => Vec3::new(1.0, 0.0, x),
    }
}

/// A ramp for elevations: black at 0° through blue and green to yellow at 90°.
fn ramp(theta_deg: f32) -> Vec3 {
    let t = (theta_deg / 90.0).clamp(0.0, 1.0);
    Vec3::new(t * t, t, (1.0 - t) * t * 4.0).min(Vec3::ONE)
}

/// Renders `aov` with one sample at each pixel centre. Returns (name suffix, image) pairs: four
/// for [`Aov::Angles`] (`theta_i`, `phi_i`, `theta_v`, `phi_v`), one otherwise (empty suffix).
/// Angles use the first punctual light as ω_i and the dataset's azimuth convention on BTF
/// materials (Bonn's elsewhere), so they read like the dataset's file names.
pub fn render_aov(
    scene: &Scene,
    settings: &RenderSettings,
    aov: Aov,
) -> Result<Vec<(String, Film)>> {
    let (w, h) = (settings.width, settings.height);
    if w == 0 || h == 0 {
        return Err(TracerError::Settings(
            "image size must be at least 1×1 (check --width/--height)".into(),
        ));
    }
    let light = scene.lights.first();
    if aov == Aov::Angles && light.is_none() {
        return Err(TracerError::Settings(format!(
            "{}: --aov angles measures θ_i, φ_i toward the first punctual light, and the scene has none; \
             add a KHR_lights_punctual light",
            scene.source.display()
        )));
    }
    let desc = select_camera(scene, &settings.camera, w as f32 / h as f32)?;
    let camera = Camera::new(&desc, w, h);
    let accel = Accel::from_scene(scene);
    let planes = if aov == Aov::Angles { 4 } else { 1 };
    let rows: Vec<Vec<[Vec3; 4]>> = (0..h)
        .into_par_iter()
        .map(|y| {
            (0..w)
                .map(|x| {
                    let film = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                    let (o, d) = camera.ray(film);
                    let Some(hit) = accel.closest(o, d, 0.0, f32::INFINITY) else {
                        return [Vec3::ZERO; 4];
                    };
                    let si = scene.interaction(hit.triangle, hit.bary, hit.t, o, d);
                    let slot = &scene.materials[si.material as usize];
                    match aov {
                        Aov::Uv => {
                            let uv = si.uv[0];
                            [Vec3::new(uv.x.rem_euclid(1.0), uv.y.rem_euclid(1.0), 0.0); 4]
                        }
                        Aov::Normal => [si.frame.n * 0.5 + Vec3::splat(0.5); 4],
                        Aov::Albedo => {
                            let bsdf = slot.material.bsdf(
                                &si,
                                &scene.images,
                                &mut crate::bsdf::VertexContext::camera(),
                            );
                            let a = match (&slot.material, &bsdf.model) {
                                (Material::Btf(m), _) => m.albedo(si.uv[0]),
                                (_, crate::bsdf::BsdfModel::Gltf(g)) => g.base_color,
                                (_, crate::bsdf::BsdfModel::Lambert(l)) => l.albedo,
                                _ => Vec3::ZERO,
                            };
                            [a; 4]
                        }
                        Aov::Angles => {
                            let convention = match &slot.material {
                                Material::Btf(m) => m.btf.source().convention(),
                                _ => AzimuthConvention::BONN,
                            };
                            let wi = light
                                .and_then(|l| l.sample_li(si.p))
                                .map(|ls| ls.wi)
                                .unwrap_or(si.frame.n);
                            let to = |v: Vec3| {
                                let s = convention.to_dataset(si.frame.to_local(v));
                                let sph = btf::Spherical::from_local(s.normalize_or_zero());
                                (sph.theta.to_degrees(), sph.phi.to_degrees(), s.z > 0.0)
                            };
                            let (ti, pi, ai) = to(wi);
                            let (tv, pv, _) = to(si.wo);
                            // Light below the horizon: the BTF contributes nothing there; show grey.
                            let grey = Vec3::splat(0.25);
                            [
                                if ai { ramp(ti) } else { grey },
                                if ai { hue(pi) } else { grey },
                                ramp(tv),
                                hue(pv),
                            ]
                        }
                    }
                })
                .collect()
        })
        .collect();
    let names: [&str; 4] = match aov {
        Aov::Angles => ["theta_i", "phi_i", "theta_v", "phi_v"],
        _ => ["", "", "", ""],
    };
    Ok((0..planes)
        .map(|k| {
            let mut film = Film::new(w, h);
            for (y, row) in rows.iter().enumerate() {
                for (x, v) in row.iter().enumerate() {
                    film.set(x as u32, y as u32, v[k]);
                }
            }
            (names[k].to_string(), film)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hue_wheel_is_continuous_and_periodic() {
        for k in 0..3600 {
            let a = k as f32 / 10.0;
            let d = (hue(a) - hue(a + 0.1)).abs().max_element();
            assert!(d < 0.01, "jump at {a}°");
        }
        assert!((hue(0.0) - hue(360.0)).abs().max_element() < 1e-5);
    }
}
