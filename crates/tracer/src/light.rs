//! Lights: KHR_lights_punctual point, spot and directional lights (the emissive triangles of the
//! scene and the choice of one light per vertex are in [`crate::light_sampler`]).
//!
//! Intensities are radiometric: a point or spot light's `intensity × color` is W/sr, a directional
//! light's is W/m² (irradiance on a surface facing it). There is no photometric (lm, lx)
//! conversion, and glTF `range` is ignored (the inverse-square law is kept exact).

use glam::Vec3;

/// A KHR_lights_punctual light in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PunctualLight {
    /// Isotropic point light.
    Point {
        /// Position.
        position: Vec3,
        /// Radiant intensity (W/sr per RGB channel).
        intensity: Vec3,
    },
    /// Spot light with glTF's smooth cone falloff.
    Spot {
        /// Position.
        position: Vec3,
        /// Unit direction the light shines along (the node's −Z).
        direction: Vec3,
        /// Radiant intensity on the axis (W/sr).
        intensity: Vec3,
        /// cos(inner cone angle).
        cos_inner: f32,
        /// cos(outer cone angle).
        cos_outer: f32,
    },
    /// Directional light.
    Directional {
        /// Unit direction the light travels along (the node's −Z).
        direction: Vec3,
        /// Irradiance at normal incidence (W/m²).
        irradiance: Vec3,
    },
}

/// Incident light from a punctual light at a point.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the point toward the light.
    pub wi: Vec3,
    /// Distance to the light (infinite for directional lights).
    pub distance: f32,
    /// Incident radiance-equivalent: the reflected radiance is `f·cos θ_i · li`.
    pub li: Vec3,
}

impl PunctualLight {
    /// Emitted power (luminance of W), the weight by which a light is chosen; `scene_radius`
    /// bounds the area a directional light falls on.
    pub fn power(&self, scene_radius: f32) -> f32 {
        use std::f32::consts::PI;
        let lum = crate::bsdf::luminance;
        match *self {
            PunctualLight::Point { intensity, .. } => 4.0 * PI * lum(intensity),
            // The cone's solid angle with the falloff taken as linear between the two angles.
            PunctualLight::Spot {
                intensity,
                cos_inner,
                cos_outer,
                ..
            } => 2.0 * PI * lum(intensity) * (1.0 - 0.5 * (cos_inner + cos_outer)),
            PunctualLight::Directional { irradiance, .. } => {
                PI * scene_radius * scene_radius * lum(irradiance)
            }
        }
    }

    /// The light arriving at `p`, or `None` when none does (behind a spot's cone, at the light).
    /// Always inlined: out of line its `Option<LightSample>` came back through memory.
    #[inline(always)]
    pub fn sample_li(&self, p: Vec3) -> Option<LightSample> {
        match *self {
            PunctualLight::Point {
                position,
                intensity,
            } => {
                let (wi, r, r2) = toward(position, p)?;
                Some(LightSample {
                    wi,
                    distance: r,
                    li: intensity / r2,
                })
            }
            PunctualLight::Spot {
                position,
                direction,
                intensity,
                cos_inner,
                cos_outer,
            } => {
                let (wi, r, r2) = toward(position, p)?;
                let cd = direction.dot(-wi);
                // glTF's recommended falloff: a smoothstep-like square of the linear ramp.
                let scale = 1.0 / (cos_inner - cos_outer).max(1e-3);
                let att = ((cd - cos_outer) * scale).clamp(0.0, 1.0);
                let att = att * att;
                (att > 0.0).then(|| LightSample {
                    wi,
                    distance: r,
                    li: intensity * att / r2,
                })
            }
            PunctualLight::Directional {
                direction,
                irradiance,
            } => Some(LightSample {
                wi: -direction,
                distance: f32::INFINITY,
                li: irradiance,
            }),
        }
    }
}

/// The unit direction from `p` to a light at `position`, the distance and its square; `None` at
/// the light itself.
fn toward(position: Vec3, p: Vec3) -> Option<(Vec3, f32, f32)> {
    let d = position - p;
    let r2 = d.length_squared();
    if r2 <= 0.0 {
        return None;
    }
    let r = r2.sqrt();
    Some((d / r, r, r2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_light_follows_inverse_square() {
        let l = PunctualLight::Point {
            position: Vec3::new(0.0, 2.0, 0.0),
            intensity: Vec3::splat(8.0),
        };
        let s = l.sample_li(Vec3::ZERO).unwrap();
        assert_eq!(s.wi, Vec3::Y);
        assert_eq!(s.distance, 2.0);
        assert_eq!(s.li, Vec3::splat(2.0));
    }

    #[test]
    fn spot_cone_falloff() {
        let l = PunctualLight::Spot {
            position: Vec3::ZERO,
            direction: Vec3::NEG_Y,
            intensity: Vec3::ONE,
            cos_inner: 0.9,
            cos_outer: 0.8,
        };
        assert_eq!(
            l.sample_li(Vec3::new(0.0, -1.0, 0.0)).unwrap().li,
            Vec3::ONE
        );
        assert!(l.sample_li(Vec3::new(1.0, -0.1, 0.0)).is_none());
        let half = Vec3::new((1.0f32 - 0.85 * 0.85).sqrt(), -0.85, 0.0);
        let s = l.sample_li(half).unwrap();
        assert!((s.li.x - 0.25).abs() < 1e-3, "{}", s.li.x);
    }
}
