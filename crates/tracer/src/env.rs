//! The environment: radiance arriving from infinitely far away, either a constant colour or a
//! latitude-longitude (equirectangular) map, importance-sampled by luminance.
//!
//! Lat-long convention (world +Y up): image column u ∈ [0, 1) is the azimuth φ = 2π(u − ½) about
//! +Y measured from −Z toward +X, so the image centre looks toward −Z (glTF's default view
//! direction) and u = ¾ toward +X; row v ∈ [0, 1) is the polar angle θ = πv from +Y, so the top row
//! is the zenith.

use crate::distribution::Distribution2D;
use crate::sampling::uniform_sphere;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;
use std::path::Path;

/// A sampled environment direction.
#[derive(Clone, Copy, Debug)]
pub struct EnvSample {
    /// Unit direction toward the environment.
    pub wi: Vec3,
    /// Radiance arriving from `wi`.
    pub le: Vec3,
    /// Solid-angle density.
    pub pdf: f32,
}

/// A lat-long radiance map.
#[derive(Clone, Debug)]
pub struct LatLongMap {
    width: usize,
    height: usize,
    texels: Vec<Vec3>,
    distribution: Distribution2D,
}

/// Environment radiance.
#[derive(Clone, Debug)]
pub enum Environment {
    /// The same radiance from every direction (black = no environment).
    Constant(Vec3),
    /// A lat-long map.
    LatLong(Box<LatLongMap>),
}

impl Default for Environment {
    fn default() -> Self {
        Environment::Constant(Vec3::ZERO)
    }
}

impl LatLongMap {
    /// Reads a lat-long map from an EXR file ([`crate::image_io::read_exr_rgb`]'s bounds), refusing
    /// NaN, infinite or negative radiance the way BTF slices are refused: such values come from a
    /// broken HDR merge, and one of them poisons every pixel that sees the sky.
    pub fn from_exr(path: &Path) -> crate::error::Result<LatLongMap> {
        let bytes =
            fileio::read_limited(path, "environment map", crate::image_io::MAX_EXR_FILE_BYTES)?;
        LatLongMap::from_exr_bytes(&bytes, path)
    }

    /// [`LatLongMap::from_exr`] on the bytes of the file; `path` names it in errors.
    pub fn from_exr_bytes(bytes: &[u8], path: &Path) -> crate::error::Result<LatLongMap> {
        let (w, h, texels) = crate::image_io::read_exr_rgb_bytes(bytes, path)?;
        let bad = texels
            .iter()
            .enumerate()
            .find(|(_, c)| !c.is_finite() || c.min_element() < 0.0);
        if let Some((i, c)) = bad {
            let count = texels
                .iter()
                .filter(|c| !c.is_finite() || c.min_element() < 0.0)
                .count();
            return Err(crate::TracerError::Image {
                path: path.to_path_buf(),
                message: format!(
                    "{count} of {} pixels hold NaN, infinite or negative radiance (the first at x {}, y {}: \
                     {:?}); an environment map must hold finite, non-negative radiance: fix the HDR merge \
                     or clamp the map (btf-trace does not alter inputs)",
                    texels.len(),
                    i % w,
                    i / w,
                    c.to_array()
                ),
            });
        }
        Ok(LatLongMap::new(w, h, texels))
    }

    /// A map from row-major linear RGB texels (row 0 = zenith).
    pub fn new(width: usize, height: usize, texels: Vec<Vec3>) -> LatLongMap {
        let weights: Vec<f32> = (0..height)
            .flat_map(|y| {
                let sin_theta = (PI * (y as f32 + 0.5) / height as f32).sin();
                let row = &texels[y * width..(y + 1) * width];
                row.iter()
                    .map(move |c| crate::bsdf::luminance(c.max(Vec3::ZERO)) * sin_theta)
            })
            .collect();
        let distribution = Distribution2D::new(&weights, width, height);
        LatLongMap {
            width,
            height,
            texels,
            distribution,
        }
    }

    fn lookup(&self, uv: Vec2) -> Vec3 {
        let x = ((uv.x * self.width as f32) as usize).min(self.width - 1);
        let y = ((uv.y * self.height as f32) as usize).min(self.height - 1);
        self.texels[y * self.width + x]
    }
}

/// Map coordinates of a unit direction.
#[inline]
pub fn direction_to_uv(d: Vec3) -> Vec2 {
    let phi = d.x.atan2(-d.z);
    let theta = d.y.clamp(-1.0, 1.0).acos();
    Vec2::new(
        (0.5 + phi / (2.0 * PI)).rem_euclid(1.0),
        (theta / PI).clamp(0.0, 1.0 - f32::EPSILON),
    )
}

/// The unit direction of map coordinates.
#[inline]
pub fn uv_to_direction(uv: Vec2) -> Vec3 {
    let phi = 2.0 * PI * (uv.x - 0.5);
    let theta = PI * uv.y;
    let (st, ct) = theta.sin_cos();
    Vec3::new(st * phi.sin(), ct, -st * phi.cos())
}

impl Environment {
    /// True when the environment contributes nothing.
    pub fn is_black(&self) -> bool {
        matches!(self, Environment::Constant(c) if *c == Vec3::ZERO)
    }

    /// Radiance arriving from direction `d` (unit, pointing away from the scene).
    pub fn le(&self, d: Vec3) -> Vec3 {
        match self {
            Environment::Constant(c) => *c,
            Environment::LatLong(m) => m.lookup(direction_to_uv(d)),
        }
    }

    /// Samples a direction in proportion to the map's luminance (uniformly for a constant).
    pub fn sample(&self, u: Vec2) -> Option<EnvSample> {
        match self {
            Environment::Constant(c) => {
                if *c == Vec3::ZERO {
                    return None;
                }
                Some(EnvSample {
                    wi: uniform_sphere(u),
                    le: *c,
                    pdf: 1.0 / (4.0 * PI),
                })
            }
            Environment::LatLong(m) => {
                let (uv, pdf_uv) = m.distribution.sample(u);
                let sin_theta = (PI * uv.y).sin();
                if pdf_uv <= 0.0 || sin_theta <= 0.0 {
                    return None;
                }
                Some(EnvSample {
                    wi: uv_to_direction(uv),
                    le: m.lookup(uv),
                    pdf: pdf_uv / (2.0 * PI * PI * sin_theta),
                })
            }
        }
    }

    /// The density [`Self::sample`] draws `d` with.
    pub fn pdf(&self, d: Vec3) -> f32 {
        match self {
            Environment::Constant(c) => {
                if *c == Vec3::ZERO {
                    0.0
                } else {
                    1.0 / (4.0 * PI)
                }
            }
            Environment::LatLong(m) => {
                let uv = direction_to_uv(d);
                let sin_theta = (PI * uv.y).sin();
                if sin_theta <= 0.0 {
                    return 0.0;
                }
                m.distribution.density(uv) / (2.0 * PI * PI * sin_theta)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;

    #[test]
    fn uv_direction_round_trip_and_orientation() {
        assert!((uv_to_direction(Vec2::new(0.5, 0.5)) - Vec3::NEG_Z).length() < 1e-6);
        assert!((uv_to_direction(Vec2::new(0.75, 0.5)) - Vec3::X).length() < 1e-6);
        assert!((uv_to_direction(Vec2::new(0.3, 0.0)) - Vec3::Y).length() < 1e-6);
        for i in 1..10 {
            for j in 0..10 {
                let uv = Vec2::new(j as f32 / 10.0 + 0.05, i as f32 / 10.0);
                assert!((direction_to_uv(uv_to_direction(uv)) - uv).length() < 1e-4);
            }
        }
    }

    /// Importance sampling estimates the map's integral ∫ L dω without bias, and pdf() agrees with
    /// the density sample() reports.
    #[test]
    fn latlong_sampling_is_consistent() {
        let (w, h) = (16, 8);
        let texels: Vec<Vec3> = (0..w * h)
            .map(|i| Vec3::splat(((i * 37) % 11) as f32 * 0.1 + 0.05))
            .collect();
        let map = LatLongMap::new(w, h, texels.clone());
        let env = Environment::LatLong(Box::new(map));
        // Reference integral: Σ L · (2π/w) · (cos θ0 − cos θ1).
        let mut reference = 0.0f64;
        for y in 0..h {
            let band =
                ((PI * y as f32 / h as f32).cos() - (PI * (y + 1) as f32 / h as f32).cos()) as f64;
            for x in 0..w {
                reference +=
                    texels[y * w + x].x as f64 * band * (2.0 * std::f64::consts::PI / w as f64);
            }
        }
        let mut s = Sampler::new(0, 0, 0);
        let n = 100_000;
        let mut acc = 0.0f64;
        let mut mismatched = 0;
        for _ in 0..n {
            let smp = env.sample(s.next_2d()).unwrap();
            // A direction on a cell border may round into the neighbouring cell.
            if (env.pdf(smp.wi) - smp.pdf).abs() > 2e-3 * smp.pdf {
                mismatched += 1;
            }
            acc += (smp.le.x / smp.pdf) as f64;
        }
        assert!(mismatched < n / 1000, "{mismatched} pdf mismatches");
        let est = acc / n as f64;
        assert!(
            (est - reference).abs() < 0.01 * reference,
            "{est} vs {reference}"
        );
    }
}
