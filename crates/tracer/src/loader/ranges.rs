//! Physical parameters of a glTF file checked against the ranges the specification gives them.
//!
//! A value outside its range (a field of view of 0 or beyond π, a negative light intensity, a
//! spot cone whose inner angle exceeds its outer one, a base colour of −1 or 1e38) does not
//! describe anything renderable: rendered anyway, it gives a black, negative or infinite image
//! with exit status 0. Each check names the object and the field, and the range.

use glam::Mat4;
use std::f32::consts::{FRAC_PI_2, PI};

/// The brightest punctual light accepted (candela for point and spot lights, lux for
/// directional ones): the sun gives about 1e5 lux; beyond this, sums of light overflow f32.
pub const MAX_LIGHT_INTENSITY: f32 = 1e15;

/// The widest range of aspect ratios a camera may ask for: beyond it, one image axis gets fewer
/// than one pixel per thousand on the other.
pub const MAX_ASPECT: f32 = 1e3;

fn in_unit(v: &[f32]) -> bool {
    v.iter().all(|x| (0.0..=1.0).contains(x))
}

/// Why `camera` (on a node with world transform `world`) cannot be rendered, if it cannot.
pub fn camera_error(camera: &gltf::Camera, world: &Mat4) -> Option<String> {
    let name = match camera.name() {
        Some(n) => format!("camera {} ({n})", camera.index()),
        None => format!("camera {}", camera.index()),
    };
    match camera.projection() {
        gltf::camera::Projection::Perspective(p) => {
            let yfov = p.yfov();
            if !(yfov > 0.0 && yfov < PI) {
                return Some(format!(
                    "{name}: perspective.yfov = {yfov} radians; a vertical field of view must lie \
                     strictly between 0 and π (e.g. 0.8 for 46°)"
                ));
            }
            if let Some(a) = p.aspect_ratio()
                && !(a.is_finite() && (1.0 / MAX_ASPECT..=MAX_ASPECT).contains(&a))
            {
                return Some(format!(
                    "{name}: perspective.aspectRatio = {a}; it must be a positive width/height \
                     between {} and {MAX_ASPECT} (or left out)",
                    1.0 / MAX_ASPECT
                ));
            }
            if p.znear() <= 0.0 || !p.znear().is_finite() {
                return Some(format!(
                    "{name}: perspective.znear = {}; it must be positive",
                    p.znear()
                ));
            }
        }
        gltf::camera::Projection::Orthographic(o) => {
            for (field, v) in [("xmag", o.xmag()), ("ymag", o.ymag())] {
                if v == 0.0 || !v.is_finite() {
                    return Some(format!(
                        "{name}: orthographic.{field} = {v}; glTF requires a finite, non-zero \
                         magnification (half the view's extent)"
                    ));
                }
            }
            let a = o.xmag().abs() / o.ymag().abs();
            if !(1.0 / MAX_ASPECT..=MAX_ASPECT).contains(&a) {
                return Some(format!(
                    "{name}: orthographic.xmag / ymag = {a}; the aspect ratio must lie between {} and {MAX_ASPECT}",
                    1.0 / MAX_ASPECT
                ));
            }
        }
    }
    let m3 = glam::Mat3::from_mat4(*world);
    let det = m3.determinant();
    if !world.is_finite() || det.abs() < 1e-12 {
        return Some(format!(
            "{name}: its node's world transform is degenerate (determinant {det}: a scale of 0 on \
             some axis, or non-finite values); a camera needs three independent axes: fix the \
             node's scale or matrix"
        ));
    }
    None
}

/// Why `light` cannot be rendered, if it cannot (KHR_lights_punctual ranges).
pub fn light_error(light: &gltf::khr_lights_punctual::Light) -> Option<String> {
    let name = match light.name() {
        Some(n) => format!("light {} ({n})", light.index()),
        None => format!("light {}", light.index()),
    };
    let color = light.color();
    if !in_unit(&color) {
        return Some(format!(
            "{name}: color = {color:?}; KHR_lights_punctual colours are linear RGB in [0, 1] \
             (put brightness in intensity)"
        ));
    }
    let i = light.intensity();
    if !(0.0..=MAX_LIGHT_INTENSITY).contains(&i) {
        return Some(format!(
            "{name}: intensity = {i}; it must lie in [0, {MAX_LIGHT_INTENSITY}] (candela or lux)"
        ));
    }
    if let gltf::khr_lights_punctual::Kind::Spot {
        inner_cone_angle,
        outer_cone_angle,
    } = light.kind()
    {
        let (inner, outer) = (inner_cone_angle, outer_cone_angle);
        if !(0.0..=FRAC_PI_2).contains(&outer) || !(0.0..outer).contains(&inner) {
            return Some(format!(
                "{name}: spot.innerConeAngle = {inner}, spot.outerConeAngle = {outer}; glTF requires \
                 0 ≤ innerConeAngle < outerConeAngle ≤ π/2"
            ));
        }
    }
    None
}

/// Why material `m`'s factors cannot be rendered, if they cannot (glTF 2.0 material ranges).
pub fn material_error(m: &gltf::Material) -> Option<String> {
    let name = match (m.index(), m.name()) {
        (Some(i), Some(n)) => format!("material {i} ({n})"),
        (Some(i), None) => format!("material {i}"),
        _ => "the default material".into(),
    };
    let pbr = m.pbr_metallic_roughness();
    let checks: [(&str, &[f32]); 4] = [
        (
            "pbrMetallicRoughness.baseColorFactor",
            &pbr.base_color_factor(),
        ),
        (
            "pbrMetallicRoughness.metallicFactor",
            &[pbr.metallic_factor()],
        ),
        (
            "pbrMetallicRoughness.roughnessFactor",
            &[pbr.roughness_factor()],
        ),
        ("emissiveFactor", &m.emissive_factor()),
    ];
    for (field, v) in checks {
        if !in_unit(v) {
            return Some(format!(
                "{name}: {field} = {v:?}; glTF requires every component in [0, 1]"
            ));
        }
    }
    if let Some(s) = m.emissive_strength()
        && !(0.0..=MAX_LIGHT_INTENSITY).contains(&s)
    {
        return Some(format!(
            "{name}: KHR_materials_emissive_strength.emissiveStrength = {s}; it must be finite and \
             non-negative"
        ));
    }
    None
}
