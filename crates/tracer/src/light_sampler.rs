//! The choice of one light per shading point: every punctual light and every emissive triangle
//! of the scene in one discrete distribution proportional to emitted power (pbrt-v4's
//! `PowerLightSampler`), drawn from an alias table in constant time. The integrator traces one shadow ray per vertex whatever the number of
//! lights, so time per sample does not grow with the light count (10⁵ point lights cost a binary
//! search, not 10⁵ shadow rays); the environment is sampled separately.
//!
//! Power is a global weight: it ignores distance and orientation, so in a scene of many lights
//! of which few matter at a point it leaves more noise than a spatial light tree (pbrt-v4's
//! default `BVHLightSampler`); see docs/DESIGN.md.

use crate::distribution::AliasTable;
use crate::light::PunctualLight;
use crate::scene::Scene;
use glam::{Vec2, Vec3};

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
    /// Area density: probability of choosing the triangle (among all lights) / its area.
    pub pdf_area: f32,
}

/// The light a shading point samples.
#[derive(Clone, Copy, Debug)]
pub enum SampledLight<'a> {
    /// A punctual light, chosen with probability `pmf`.
    Punctual {
        /// The light.
        light: &'a PunctualLight,
        /// Probability of the choice.
        pmf: f32,
    },
    /// A point on an emissive triangle.
    Area(AreaSample),
}

/// All lights of a scene, chosen in proportion to their emitted power.
#[derive(Clone, Debug)]
pub struct LightSampler {
    /// Punctual lights first (scene order), then the emissive triangles.
    distribution: AliasTable,
    punctual: usize,
    triangles: Vec<u32>,
    /// For each scene triangle, its index in `triangles`, or `u32::MAX`.
    index_of: Vec<u32>,
    /// With a single light, the table's only answer (item 0 and its probability, whatever the
    /// bits): the choice is then not worked out per vertex.
    only: Option<(usize, f32)>,
}

impl LightSampler {
    /// Collects the scene's punctual lights and every triangle whose material emits.
    pub fn new(scene: &Scene) -> LightSampler {
        let radius = scene
            .bounds()
            .map(|(lo, hi)| 0.5 * (hi - lo).length())
            .unwrap_or(1.0);
        let mut weights: Vec<f32> = scene.lights.iter().map(|l| l.power(radius)).collect();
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
        let distribution = AliasTable::new(&weights);
        // A one-entry table keeps its item for every u (threshold u32::MAX, alias itself).
        let only = if distribution.len() == 1 {
            distribution.sample(0)
        } else {
            None
        };
        LightSampler {
            distribution,
            punctual: scene.lights.len(),
            triangles,
            index_of,
            only,
        }
    }

    /// True when the scene has no lights besides the environment.
    pub fn is_empty(&self) -> bool {
        self.distribution.is_empty()
    }

    /// Number of lights (punctual lights and emissive triangles).
    pub fn len(&self) -> usize {
        self.punctual + self.triangles.len()
    }

    /// True when the scene has emissive triangles.
    pub fn has_area_lights(&self) -> bool {
        !self.triangles.is_empty()
    }

    /// Chooses a light by power with the 32 uniform bits `u_pick`; for a triangle, a uniform
    /// point on it from `u`.
    #[inline]
    pub fn sample<'s>(&self, scene: &'s Scene, u_pick: u32, u: Vec2) -> Option<SampledLight<'s>> {
        // Among many lights, the table entry and the light are two cache misses in a row: ask
        // for the bucket's own light while the entry loads (it is the choice most of the time).
        let (k, pmf) = match self.only {
            Some(choice) => choice,
            None => {
                let own = self.distribution.bucket(u_pick);
                if own < self.punctual {
                    prefetch(&scene.lights[own]);
                }
                self.distribution.sample(u_pick)?
            }
        };
        if pmf <= 0.0 {
            return None;
        }
        if k < self.punctual {
            return Some(SampledLight::Punctual {
                light: &scene.lights[k],
                pmf,
            });
        }
        let tri = self.triangles[k - self.punctual];
        let area = scene.triangles[tri as usize].area;
        let bary = crate::sampling::uniform_triangle(u);
        let (pos, n, uv) = scene.point_on(tri, bary);
        Some(SampledLight::Area(AreaSample {
            triangle: tri,
            bary,
            p: pos,
            n,
            uv,
            pdf_area: pmf / area,
        }))
    }

    /// The probability of choosing punctual light `i`.
    pub fn pmf_punctual(&self, i: usize) -> f32 {
        if i < self.punctual {
            self.distribution.pmf(i)
        } else {
            0.0
        }
    }

    /// The area density with which [`Self::sample`] picks a point on scene triangle `tri`.
    pub fn pdf_area(&self, scene: &Scene, tri: u32) -> f32 {
        match self.index_of.get(tri as usize) {
            Some(&k) if k != u32::MAX => {
                self.distribution.pmf(self.punctual + k as usize)
                    / scene.triangles[tri as usize].area
            }
            _ => 0.0,
        }
    }
}

/// Asks for the cache line holding `x` (a hint: nothing is read).
#[inline(always)]
fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `_mm_prefetch` never faults and does not dereference in the language's sense.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            x as *const T as *const i8,
        )
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{Material, MaterialSlot};
    use crate::scene::{MeshData, SceneBuilder};

    /// Punctual lights and emissive triangles are chosen in proportion to their power, and the
    /// probabilities the sampler reports are those with which it chooses.
    #[test]
    fn choice_follows_power() {
        let mut b = SceneBuilder::new("lights");
        let m = b.add_material(MaterialSlot {
            name: None,
            double_sided: false,
            material: Material::Lambert {
                albedo: Vec3::ZERO,
                emission: Vec3::ONE,
            },
        });
        // One emissive triangle of area 0.5: power π · 0.5 (one-sided, unit radiance).
        b.add_mesh(
            &MeshData {
                positions: vec![Vec3::ZERO, Vec3::X, Vec3::Z],
                normals: vec![Vec3::Y; 3],
                indices: vec![[0, 2, 1]],
                ..MeshData::default()
            },
            m,
        );
        // Point light of power 4π·0.5 and a spot of power 2π·1·(1 − 0.8).
        b.add_light(PunctualLight::Point {
            position: Vec3::Y,
            intensity: Vec3::splat(0.5),
        });
        b.add_light(PunctualLight::Spot {
            position: Vec3::Y,
            direction: Vec3::NEG_Y,
            intensity: Vec3::ONE,
            cos_inner: 0.9,
            cos_outer: 0.7,
        });
        let scene = b.build();
        let ls = LightSampler::new(&scene);
        let pi = std::f32::consts::PI;
        let powers = [4.0 * pi * 0.5, 2.0 * pi * 0.2, pi * 0.5];
        let total: f32 = powers.iter().sum();
        assert!((ls.pmf_punctual(0) - powers[0] / total).abs() < 1e-6);
        assert!((ls.pmf_punctual(1) - powers[1] / total).abs() < 1e-6);
        assert!((ls.pdf_area(&scene, 0) * 0.5 - powers[2] / total).abs() < 1e-6);
        let n = 100_000;
        let mut counts = [0u32; 3];
        let mut rng = crate::sampler::Sampler::new(1, 0, 0);
        for _ in 0..n {
            match ls.sample(&scene, rng.next_u32(), rng.next_2d()).unwrap() {
                SampledLight::Punctual { light, pmf } => {
                    let i = usize::from(matches!(light, PunctualLight::Spot { .. }));
                    assert_eq!(pmf, ls.pmf_punctual(i));
                    counts[i] += 1;
                }
                SampledLight::Area(a) => {
                    assert_eq!(a.pdf_area, ls.pdf_area(&scene, a.triangle));
                    counts[2] += 1;
                }
            }
        }
        for (c, p) in counts.iter().zip(powers) {
            let f = *c as f32 / n as f32;
            // Binomial standard error ≤ 1.6e-3 at n = 10^5.
            assert!((f - p / total).abs() < 8e-3, "{f} vs {}", p / total);
        }
    }
}
