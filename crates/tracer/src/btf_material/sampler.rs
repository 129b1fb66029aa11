//! Importance sampling of ω_i for a measured BTF (see the module docs of [`super`]).

use crate::bsdf::luminance;
use crate::distribution::Distribution2D;
use btf::{Btf, SliceMeans, Weights3};
use glam::{Vec2, Vec3};
use std::f32::consts::TAU;

/// Cos θ bins of the sampling tables (equal solid angle: uniform in cos θ).
const COS_BINS: usize = 16;
/// Azimuth bins of the sampling tables.
const PHI_BINS: usize = 32;
/// Probability of drawing from the uniform hemisphere instead of the tables.
pub(crate) const UNIFORM_FRACTION: f32 = 0.2;

/// Importance sampling of ω_i for a given ω_o from per-view tables of mean reflectance.
pub struct BtfSampler {
    tables: Vec<Distribution2D>,
}

impl BtfSampler {
    /// Builds one table per measured view from the dataset's per-slice mean colours.
    pub fn new(btf: &Btf, means: SliceMeans<'_>) -> BtfSampler {
        let source = btf.source();
        let convention = source.convention();
        let nv = source.views().len();
        let tables = (0..nv)
            .map(|v| {
                let wo = convention.from_dataset(source.views().directions()[v]);
                let mut w = vec![0.0f32; COS_BINS * PHI_BINS];
                for t in 0..COS_BINS {
                    let cos_t = (t as f32 + 0.5) / COS_BINS as f32;
                    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                    for p in 0..PHI_BINS {
                        let phi = (p as f32 + 0.5) / PHI_BINS as f32 * TAU;
                        let wi = Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
                        let value = btf
                            .weights(wi, wo.normalize())
                            .map(|(pairs, n)| {
                                pairs[..n]
                                    .iter()
                                    .map(|&(l, vv, wt)| wt * luminance(means.get(l, vv)).max(0.0))
                                    .sum::<f32>()
                            })
                            .unwrap_or(0.0);
                        w[t * PHI_BINS + p] = value;
                    }
                }
                if w.iter().all(|&x| x <= 0.0) {
                    w.iter_mut().for_each(|x| *x = 1.0);
                }
                Distribution2D::new(&w, PHI_BINS, COS_BINS)
            })
            .collect();
        BtfSampler { tables }
    }

    /// Draws local ω_i for the ω_o whose view interpolation weights are `views`
    /// ([`Btf::view_weights`]); returns it with its solid-angle density.
    pub fn sample(&self, views: &Weights3, u: Vec2, uc: f32) -> Option<(Vec3, f32)> {
        let wi = if uc < UNIFORM_FRACTION {
            let z = u.x;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = TAU * u.y;
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        } else {
            // Reuse uc to pick the view: remap the part above the uniform fraction to [0, 1).
            let mut x = (uc - UNIFORM_FRACTION) / (1.0 - UNIFORM_FRACTION);
            let mut pick = views[0].0;
            for &(v, w) in views {
                if w <= 0.0 {
                    continue;
                }
                pick = v;
                if x < w {
                    break;
                }
                x -= w;
            }
            let (p, _) = self.tables[pick as usize].sample(u);
            let cos_t = p.y.clamp(0.0, 1.0);
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let phi = p.x * TAU;
            Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
        };
        let pdf = self.pdf(views, wi);
        (pdf > 0.0).then_some((wi, pdf))
    }

    /// The density [`Self::sample`] draws local `wi` with, for view weights `views`.
    pub fn pdf(&self, views: &Weights3, wi: Vec3) -> f32 {
        if wi.z <= 0.0 {
            return 0.0;
        }
        let phi = wi.y.atan2(wi.x).rem_euclid(TAU);
        let p = Vec2::new((phi / TAU).min(0.999_999), wi.z.min(0.999_999));
        let table: f32 = views
            .iter()
            .filter(|&&(_, w)| w > 0.0)
            .map(|&(v, w)| w * self.tables[v as usize].density(p))
            .sum::<f32>()
            / TAU;
        UNIFORM_FRACTION / TAU + (1.0 - UNIFORM_FRACTION) * table
    }
}
