//! Unidirectional path tracing with next-event estimation and multiple importance sampling.
//!
//! At every scattering vertex the estimator adds (a) one light chosen by power among the punctual
//! lights (delta lights: no MIS) and the emissive triangles (a uniform point on the triangle), and
//! (b) one environment direction, area lights and environment weighted by the power heuristic
//! against BSDF sampling; then it samples the BSDF to
//! continue the path, and the emitters such a ray hits are weighted by the same heuristic. Russian
//! roulette starts after [`RR_DEPTH`] scattering events by default. `max_depth` counts scattering events: 1 is
//! direct lighting only, 0 shows emitters and the environment alone.

use crate::accel::Accel;
use crate::env::Environment;
use crate::light_sampler::{LightSampler, SampledLight};
use crate::sampler::PixelSampler;
use crate::sampling::power_heuristic;
use crate::scene::Scene;
use glam::Vec3;

/// Scene-wide state the integrator reads (shared by all threads).
pub struct Integrator<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Its BVH.
    pub accel: &'a Accel,
    /// Its lights (punctual and emissive triangles), chosen by power.
    pub lights: &'a LightSampler,
    /// The environment.
    pub env: &'a Environment,
    /// Maximum number of scattering events per path.
    pub max_depth: u32,
    /// Russian roulette begins after this many scattering events.
    pub rr_depth: u32,
}

/// Per-thread ray counts.
#[derive(Clone, Copy, Debug, Default)]
pub struct RayCounters {
    /// Closest-hit rays traced (camera and continuation rays).
    pub closest: u64,
    /// Shadow rays traced.
    pub shadow: u64,
}

/// Russian roulette begins after this many scattering events unless set otherwise (pbrt-v4 starts
/// after 1, Mitsuba 3 after 5: later costs time per sample and saves variance). 5 was the most
/// efficient of 1–8 on both render-bench scenes (docs/DESIGN.md §10).
pub const RR_DEPTH: u32 = 5;

/// What light sampling goes on with toward `wi`: `Some(f)` (f known, or `None` = evaluate once
/// visible), or `None` to skip the light. Always inlined (was a closure the compiler kept out of
/// line, its nested `Option` returned through memory at every vertex).
#[inline(always)]
fn light_value(
    bsdf: &crate::bsdf::Bsdf<'_>,
    visibility_first: bool,
    wo: Vec3,
    wi: Vec3,
) -> Option<Option<Vec3>> {
    if visibility_first {
        let may = bsdf.may_reflect(wo, wi);
        if may {
            bsdf.prefetch(wo, wi);
        }
        may.then_some(None)
    } else {
        let f = bsdf.eval(wo, wi);
        (f != Vec3::ZERO).then_some(Some(f))
    }
}

/// Applies a deferred bounce's value f/pdf to `beta`, if there is one: false when the path
/// carries nothing after it (zero or not finite) and ends.
#[inline(always)]
fn apply_deferred(
    beta: &mut Vec3,
    pending: Option<(crate::bsdf::Bsdf<'_>, crate::bsdf::DeferredSample)>,
) -> bool {
    if let Some((b, s)) = pending {
        *beta *= b.value(&s) / s.pdf;
        return *beta != Vec3::ZERO && beta.is_finite();
    }
    true
}

impl Integrator<'_> {
    /// Ray offset scale at `p`.
    #[inline]
    fn eps(p: Vec3) -> f32 {
        1e-4 * (1.0 + p.abs().max_element())
    }

    /// Radiance arriving along the ray (origin `o`, unit direction `d`).
    pub fn li(
        &self,
        mut o: Vec3,
        mut d: Vec3,
        sampler: &mut PixelSampler,
        counters: &mut RayCounters,
    ) -> Vec3 {
        let scene = self.scene;
        let mut radiance = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        // Solid-angle pdf of the BSDF sample that produced the current ray (0 for camera rays).
        let mut prev_pdf = 0.0f32;
        let mut depth = 0u32;
        let env_sampled = !self.env.is_black();
        // A bounce off an expensive BSDF whose value is worked out after its ray is traced.
        let mut pending: Option<(crate::bsdf::Bsdf<'_>, crate::bsdf::DeferredSample)> = None;
        loop {
            counters.closest += 1;
            let hit = self.accel.closest(o, d, 0.0, f32::INFINITY);
            // A deferred bounce's value is needed only if the ray sees something: a ray that
            // escapes into a black environment ends the path whatever beta is, so its (expensive)
            // evaluation is skipped. The same image: the value would only scale a zero.
            let Some(hit) = hit else {
                let le = self.env.le(d);
                if le != Vec3::ZERO {
                    if !apply_deferred(&mut beta, pending.take()) {
                        break;
                    }
                    let w = if depth == 0 || !env_sampled {
                        1.0
                    } else {
                        power_heuristic(prev_pdf, self.env.pdf(d))
                    };
                    radiance += beta * le * w;
                }
                break;
            };
            if !apply_deferred(&mut beta, pending.take()) {
                break;
            }
            let si = scene.interaction(hit.triangle, hit.bary, hit.t, o, d);
            let Some(slot) = scene.materials.get(si.material as usize) else {
                break;
            };
            let le = slot.emission(&si, &scene.images);
            if le != Vec3::ZERO {
                let w = if depth == 0 {
                    1.0
                } else {
                    let cos_l = si.ng.dot(si.wo).abs();
                    let pdf_l =
                        self.lights.pdf_area(scene, hit.triangle) * hit.t * hit.t / cos_l.max(1e-8);
                    power_heuristic(prev_pdf, pdf_l)
                };
                radiance += beta * le * w;
            }
            if depth >= self.max_depth {
                break;
            }
            let bsdf = slot.material.bsdf(
                &si,
                &scene.images,
                &mut crate::bsdf::VertexContext::new(depth, sampler),
            );
            let wo = si.wo;
            let eps = Self::eps(si.p);
            // Light sampling: Some(f) to go on with (f known, or None = evaluate once visible), None
            // to skip the light. An expensive BSDF is evaluated only for lights the shadow ray
            // sees; the values, and so the image, are the same either way.
            let visibility_first = bsdf.is_expensive();
            let light_f = |wi: Vec3| light_value(&bsdf, visibility_first, wo, wi);

            // (a) One light, chosen by power among the punctual lights and emissive triangles.
            // Numbers are drawn only for choices the scene has (the same for every path, so the
            // dimensions stay aligned across a pixel's samples): a light choice among several, a
            // point on an emissive triangle.
            let u_pick = if self.lights.len() > 1 {
                sampler.next_uniform_u32()
            } else {
                0
            };
            let u_tri = if self.lights.has_area_lights() {
                sampler.next_2d()
            } else {
                glam::Vec2::ZERO
            };
            match self.lights.sample(scene, u_pick, u_tri) {
                Some(SampledLight::Punctual { light, pmf }) => {
                    if let Some(ls) = light.sample_li(si.p)
                        && let Some(f) = light_f(ls.wi)
                    {
                        let origin = si.spawn_origin(ls.wi);
                        let tmax = if ls.distance.is_finite() {
                            ls.distance * (1.0 - 1e-4) - eps
                        } else {
                            f32::INFINITY
                        };
                        counters.shadow += 1;
                        if !self.accel.occluded(origin, ls.wi, 0.0, tmax) {
                            let f = f.unwrap_or_else(|| bsdf.eval(wo, ls.wi));
                            radiance += beta * f * ls.li / pmf;
                        }
                    }
                }
                Some(SampledLight::Area(a)) => {
                    let to = a.p - si.p;
                    let dist2 = to.length_squared();
                    if dist2 > 0.0 {
                        let dist = dist2.sqrt();
                        let wi = to / dist;
                        let cos_front = a.n.dot(-wi);
                        let light_slot = &scene.materials
                            [scene.triangles[a.triangle as usize].material as usize];
                        let visible_side = cos_front > 0.0 || light_slot.double_sided;
                        let cos_l = cos_front.abs();
                        if visible_side
                            && cos_l > 1e-8
                            && let Some(f) = light_f(wi)
                        {
                            let le = light_slot.material.emission_at(&a.uv, &scene.images);
                            let pdf_l = a.pdf_area * dist2 / cos_l;
                            let origin = si.spawn_origin(wi);
                            let tmax = dist * (1.0 - 1e-4) - 2.0 * eps;
                            counters.shadow += 1;
                            if le != Vec3::ZERO
                                && pdf_l > 0.0
                                && !self.accel.occluded(origin, wi, 0.0, tmax)
                            {
                                let f = f.unwrap_or_else(|| bsdf.eval(wo, wi));
                                let w = power_heuristic(pdf_l, bsdf.pdf(wo, wi));
                                radiance += beta * f * le * (w / pdf_l);
                            }
                        }
                    }
                }
                None => {}
            }

            // (b) Environment (its numbers are drawn only when there is one to sample).
            if env_sampled
                && let Some(es) = self.env.sample(sampler.next_2d())
                && es.le != Vec3::ZERO
                && let Some(f) = light_f(es.wi)
            {
                counters.shadow += 1;
                if !self
                    .accel
                    .occluded(si.spawn_origin(es.wi), es.wi, 0.0, f32::INFINITY)
                {
                    let f = f.unwrap_or_else(|| bsdf.eval(wo, es.wi));
                    let w = power_heuristic(es.pdf, bsdf.pdf(wo, es.wi));
                    radiance += beta * f * es.le * (w / es.pdf);
                }
            }

            // Continue the path by sampling the BSDF.
            let u_bsdf = sampler.next_2d();
            // Lobe choice and roulette as one point: one draw instead of two. A Lambertian BSDF
            // has one lobe, and before the roulette starts nothing reads u_rr: then the point is
            // skipped, not computed (the dimensions after it, and so the image, are the same).
            let glam::Vec2 { x: u_lobe, y: u_rr } =
                if depth + 1 < self.rr_depth && bsdf.is_single_lobe() {
                    sampler.skip_2d();
                    glam::Vec2::ZERO
                } else {
                    sampler.next_2d()
                };
            if visibility_first && depth + 1 < self.rr_depth {
                // No roulette at the next depth, so nothing needs the value before the ray is
                // traced: trace it while the BSDF's slices load (the same value, applied after).
                let Some(s) = bsdf.sample_deferred(wo, u_bsdf, u_lobe) else {
                    break;
                };
                prev_pdf = s.pdf;
                depth += 1;
                o = si.spawn_origin(s.wi);
                d = s.wi;
                pending = Some((bsdf, s));
                continue;
            }
            let Some((bs, weight)) = bsdf.sample_weighted(wo, u_bsdf, u_lobe) else {
                break;
            };
            beta *= weight;
            prev_pdf = bs.pdf;
            depth += 1;
            if depth >= self.rr_depth {
                let q = beta.max_element().min(0.95);
                if q <= 0.0 || u_rr >= q {
                    break;
                }
                beta /= q;
            }
            if beta == Vec3::ZERO || !beta.is_finite() {
                break;
            }
            o = si.spawn_origin(bs.wi);
            d = bs.wi;
        }
        if radiance.is_finite() {
            radiance
        } else {
            Vec3::ZERO
        }
    }
}
