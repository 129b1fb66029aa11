//! Lights: KHR_lights_punctual point, spot and directional lights, and the emissive triangles of
//! the scene sampled by power.
//!
//! Intensities are radiometric: a point or spot light's `intensity × color` is W/sr, a directional
//! light's is W/m² (irradiance on a surface facing it). There is no photometric (lm, lx)
//! conversion, and glTF `range` is ignored (the inverse-square law is kept exact).

use crate::distribution::Distribution1D;
use crate::scene::Scene;
use glam::{Vec2, Vec3};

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
    /// The light arriving at `p`, or `None` when none does (behind a spot's cone, at the light).
    pub fn sample_li(&self, p: Vec3) -> Option<LightSample> {
        match *self {
            PunctualLight::Point {
                position,
                intensity,
            } => {
                let d = position - p;
                let r2 = d.length_squared();
                if r2 <= 0.0 {
                    return None;
                }
                let r = r2.sqrt();
                Some(LightSample {
                    wi: d / r,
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
                let d = position - p;
                let r2 = d.length_squared();
                if r2 <= 0.0 {
                    return None;
                }
                let r = r2.sqrt();
                let wi = d / r;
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

/// A sampled point on an emissive triangle.
#[derive(Clone, Copy, Debug)]
pub struct AreaSample {
    /// The triangle.
    pub triangle: u32,
    /// Barycentrics.
    pub bary: Vec2,
    /// Point on the light.
    pub p: Vec3,
    /// Front normal of the triangle.
    pub n: Vec3,
    /// UV sets at the point.
    pub uv: [Vec2; 2],
    /// Area density (probability of the triangle / its area).
    pub pdf_area: f32,
}

/// The scene's emissive triangles, chosen in proportion to their emitted power.
#[derive(Clone, Debug)]
pub struct AreaLights {
    triangles: Vec<u32>,
    distribution: Distribution1D,
    /// For each scene triangle, its index in `triangles`, or `u32::MAX`.
    index_of: Vec<u32>,
}

impl AreaLights {
    /// Collects every triangle whose material emits.
    pub fn new(scene: &Scene) -> AreaLights {
        let scales: Vec<f32> = scene
            .materials
            .iter()
            .map(|m| crate::bsdf::luminance(m.emission_scale(&scene.images)))
            .collect();
        let sides: Vec<f32> = scene
            .materials
            .iter()
            .map(|m| if m.double_sided { 2.0 } else { 1.0 })
            .collect();
        let mut triangles = Vec::new();
        let mut weights = Vec::new();
        let mut index_of = vec![u32::MAX; scene.triangles.len()];
        for (i, t) in scene.triangles.iter().enumerate() {
            let m = t.material as usize;
            let s = scales.get(m).copied().unwrap_or(0.0);
            if s > 0.0 {
                index_of[i] = triangles.len() as u32;
                triangles.push(i as u32);
                weights.push(s * t.area * sides[m] * std::f32::consts::PI);
            }
        }
        AreaLights {
            distribution: Distribution1D::new(&weights),
            triangles,
            index_of,
        }
    }

    /// True when the scene has no emissive triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Picks a triangle by power and a uniform point on it.
    pub fn sample(&self, scene: &Scene, u_pick: f32, u: Vec2) -> Option<AreaSample> {
        if self.triangles.is_empty() {
            return None;
        }
        let (k, p, _) = self.distribution.sample_discrete(u_pick);
        let tri = self.triangles[k];
        let area = scene.triangles[tri as usize].area;
        let bary = crate::sampling::uniform_triangle(u);
        let (pos, n, uv) = scene.point_on(tri, bary);
        Some(AreaSample {
            triangle: tri,
            bary,
            p: pos,
            n,
            uv,
            pdf_area: p / area,
        })
    }

    /// The area density with which [`Self::sample`] picks a point on scene triangle `tri`.
    pub fn pdf_area(&self, scene: &Scene, tri: u32) -> f32 {
        match self.index_of.get(tri as usize) {
            Some(&k) if k != u32::MAX => {
                self.distribution.pmf(k as usize) / scene.triangles[tri as usize].area
            }
            _ => 0.0,
        }
    }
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
