//! Ray acceleration: an obvhs CWBVH (8-wide compressed BVH, SIMD traversal) over all world-space
//! triangles.
//!
//! obvhs reports primitives in BVH order; we keep the triangles reordered into that order (so the
//! intersection callback reads them sequentially) and map hits back to the input order through
//! `primitive_indices`. Barycentrics come from `RtTriangle::compute_barycentric` — in obvhs 0.4.0
//! `Triangle::compute_barycentric` returns values scaled by the triangle's doubled area.
//!
//! The traversal loops are obvhs' own (its exported `traverse!` macro) compiled twice: for the
//! x86-64 baseline and, chosen at run time when the CPU has them, with AVX2/FMA/BMI/LZCNT enabled
//! (no global target-cpu flag; the same arithmetic, so the same images). The environment variable
//! `BTF_TRACE_NO_SIMD_DISPATCH` forces the baseline build, for measuring the difference.

use glam::{UVec2, Vec2, Vec3, Vec3A};
use obvhs::{
    BvhBuildParams,
    cwbvh::{CwBvh, builder::build_cwbvh_from_tris},
    ray::{Ray, RayHit},
    rt_triangle::RtTriangle,
    triangle::Triangle as ObTriangle,
};
use std::time::Duration;

/// A closest hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Triangle index in input order.
    pub triangle: u32,
    /// Distance along the ray (in units of the direction's length).
    pub t: f32,
    /// Barycentrics (b1, b2): P = (1 − b1 − b2)·v0 + b1·v1 + b2·v2.
    pub bary: Vec2,
}

/// The direction with negative zeros made positive. obvhs 0.4 picks the traversal octant from
/// `d < 0` but the slab test from the sign of `1/d`, so a `-0.0` component (e.g. from negating an
/// axis) makes the two disagree and the ray misses everything.
#[inline]
fn canonical(d: Vec3) -> Vec3A {
    Vec3A::from(d) + Vec3A::ZERO
}

/// The BVH with its triangles in BVH order.
pub struct Accel {
    bvh: Option<CwBvh>,
    tris: Vec<RtTriangle>,
    /// `input_index[k]` = input-order index of `tris[k]`.
    input_index: Vec<u32>,
    /// The CPU runs the x86-64-v3 traversal kernels (AVX2, FMA, BMI1/2, LZCNT).
    x86_v3: bool,
}

impl std::fmt::Debug for Accel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Accel")
            .field("triangles", &self.tris.len())
            .finish()
    }
}

impl Accel {
    /// Builds the BVH over triangles given as three vertices each (PLOC `medium_build`, which the
    /// obvhs author tunes to Embree's build time with faster traversal).
    pub fn build(triangles: &[[Vec3; 3]]) -> Accel {
        if triangles.is_empty() {
            return Accel {
                bvh: None,
                tris: Vec::new(),
                input_index: Vec::new(),
                x86_v3: false,
            };
        }
        let ob: Vec<ObTriangle> = triangles
            .iter()
            .map(|t| ObTriangle {
                v0: Vec3A::from(t[0]),
                v1: Vec3A::from(t[1]),
                v2: Vec3A::from(t[2]),
            })
            .collect();
        let bvh = build_cwbvh_from_tris(
            &ob,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        Accel::from_cwbvh(bvh, &ob)
    }

    /// The accelerator over a CWBVH built from `ob` (see [`crate::refit`]).
    pub(crate) fn from_cwbvh(bvh: CwBvh, ob: &[ObTriangle]) -> Accel {
        let tris = bvh
            .primitive_indices
            .iter()
            .map(|&i| RtTriangle::from(&ob[i as usize]))
            .collect();
        let input_index = bvh.primitive_indices.clone();
        Accel {
            bvh: Some(bvh),
            tris,
            input_index,
            x86_v3: has_x86_v3() && std::env::var_os("BTF_TRACE_NO_SIMD_DISPATCH").is_none(),
        }
    }

    /// Builds the BVH over a scene's triangles.
    pub fn from_scene(scene: &crate::scene::Scene) -> Accel {
        let tris: Vec<[Vec3; 3]> = scene
            .triangles
            .iter()
            .map(|t| t.v.map(|i| scene.vertices[i as usize].p))
            .collect();
        Accel::build(&tris)
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// True when there is nothing to hit.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// The closest hit with t in [tmin, tmax].
    #[inline]
    pub fn closest(&self, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let ray = Ray::new(origin.into(), canonical(dir), tmin, tmax);
        let found = dispatch!(
            self.x86_v3,
            closest_v3,
            closest_generic,
            bvh,
            &self.tris,
            ray
        );
        let (k, t) = found?;
        let k = k as usize;
        let bary = self.tris[k].compute_barycentric(&ray);
        Some(Hit {
            triangle: self.input_index[k],
            t,
            bary,
        })
    }

    /// True when something lies on the ray with t in [tmin, tmax]; stops at the first hit.
    #[inline]
    pub fn occluded(&self, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> bool {
        match &self.bvh {
            None => false,
            Some(bvh) => {
                let ray = Ray::new(origin.into(), canonical(dir), tmin, tmax);
                dispatch!(
                    self.x86_v3,
                    occluded_v3,
                    occluded_generic,
                    bvh,
                    &self.tris,
                    ray
                )
            }
        }
    }
}

/// Calls the x86-64-v3 (AVX2, FMA, BMI, LZCNT) build of a traversal kernel when the CPU has those
/// features (checked once, when the accelerator is made), else the baseline build.
macro_rules! dispatch {
    ($v3:expr, $fast:ident, $base:ident, $($arg:expr),*) => {{
        #[cfg(target_arch = "x86_64")]
        {
            if $v3 {
                // SAFETY: `$v3` is true only when the CPU reported every feature `$fast` enables.
                unsafe { $fast($($arg),*) }
            } else {
                $base($($arg),*)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = $v3;
            $base($($arg),*)
        }
    }};
}
use dispatch;

/// True when the CPU runs the x86-64-v3 kernels (always false elsewhere).
fn has_x86_v3() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("bmi1")
            && std::arch::is_x86_feature_detected!("bmi2")
            && std::arch::is_x86_feature_detected!("lzcnt")
            && std::arch::is_x86_feature_detected!("popcnt")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Closest-hit traversal: (BVH-order triangle, t) of the nearest hit. The body is obvhs' own
/// `ray_traverse` (its exported `traverse!` macro), so both builds compute the same numbers; only
/// the instructions differ (the arithmetic has no fused operations to contract, the images are
/// bit-identical).
#[inline(always)]
fn closest_body(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> Option<(u32, f32)> {
    let mut traverse_ray = ray;
    let mut state = bvh.new_traversal(ray.direction);
    let mut node;
    let mut hit = RayHit::none();
    obvhs::traverse!(
        bvh,
        node,
        state,
        node.intersect_ray(&traverse_ray, state.oct_inv4),
        {
            let t = tris[state.primitive_id as usize].intersect(&traverse_ray);
            if t < traverse_ray.tmax {
                hit.primitive_id = state.primitive_id;
                hit.t = t;
                traverse_ray.tmax = t;
            }
        }
    );
    (hit.t < ray.tmax).then_some((hit.primitive_id, hit.t))
}

/// Any-hit traversal: true when some triangle lies on the ray (stops at the first).
#[inline(always)]
fn occluded_body(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> bool {
    let mut state = bvh.new_traversal(ray.direction);
    let mut node;
    let mut occluded = false;
    'outer: {
        obvhs::traverse!(
            bvh,
            node,
            state,
            node.intersect_ray(&ray, state.oct_inv4),
            {
                if tris[state.primitive_id as usize].intersect(&ray) < ray.tmax {
                    occluded = true;
                    break 'outer;
                }
            }
        );
    }
    occluded
}

fn closest_generic(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> Option<(u32, f32)> {
    closest_body(bvh, tris, ray)
}

fn occluded_generic(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> bool {
    occluded_body(bvh, tris, ray)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
fn closest_v3(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> Option<(u32, f32)> {
    closest_body(bvh, tris, ray)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
fn occluded_v3(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> bool {
    occluded_body(bvh, tris, ray)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;

    /// Brute-force reference for closest hits.
    fn brute(tris: &[[Vec3; 3]], o: Vec3, d: Vec3) -> Option<(u32, f32)> {
        let mut best: Option<(u32, f32)> = None;
        for (i, t) in tris.iter().enumerate() {
            let e1 = t[1] - t[0];
            let e2 = t[2] - t[0];
            let pv = d.cross(e2);
            let det = e1.dot(pv);
            if det.abs() < 1e-12 {
                continue;
            }
            let inv = 1.0 / det;
            let tv = o - t[0];
            let u = tv.dot(pv) * inv;
            let qv = tv.cross(e1);
            let v = d.dot(qv) * inv;
            let tt = e2.dot(qv) * inv;
            if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && tt > 0.0 && best.is_none_or(|b| tt < b.1) {
                best = Some((i as u32, tt));
            }
        }
        best
    }

    #[test]
    fn closest_hit_matches_brute_force_and_barycentrics_reconstruct_the_point() {
        let mut s = Sampler::new(11, 0, 0);
        let mut r3 = || Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - Vec3::ONE;
        let tris: Vec<[Vec3; 3]> = (0..300)
            .map(|_| {
                let c = r3();
                [c + r3() * 0.3, c + r3() * 0.3, c + r3() * 0.3]
            })
            .collect();
        let accel = Accel::build(&tris);
        let mut checked = 0;
        for _ in 0..2000 {
            let o = r3() * 2.0;
            let d = r3().normalize();
            let got = accel.closest(o, d, 0.0, f32::INFINITY);
            let want = brute(&tris, o, d);
            match (got, want) {
                (Some(h), Some((i, t))) => {
                    // Ties at shared depths are vanishingly rare with random triangles.
                    assert!((h.t - t).abs() < 1e-4 * (1.0 + t), "t {} vs {}", h.t, t);
                    assert_eq!(h.triangle, i);
                    let tr = tris[h.triangle as usize];
                    let p =
                        tr[0] * (1.0 - h.bary.x - h.bary.y) + tr[1] * h.bary.x + tr[2] * h.bary.y;
                    assert!((p - (o + d * h.t)).length() < 1e-4, "barycentric point off");
                    assert!(!accel.occluded(o, d, 0.0, h.t * 0.999) || h.t < 1e-3);
                    assert!(accel.occluded(o, d, 0.0, h.t * 1.001));
                    checked += 1;
                }
                (None, None) => assert!(!accel.occluded(o, d, 0.0, f32::INFINITY)),
                (g, w) => panic!("bvh {g:?} vs brute force {w:?}"),
            }
        }
        assert!(checked > 100, "too few hits to mean anything: {checked}");
    }

    #[test]
    fn negative_zero_direction_components_still_hit() {
        let s = 4.0;
        let p = [
            Vec3::new(-s, 0.0, -s),
            Vec3::new(s, 0.0, -s),
            Vec3::new(s, 0.0, s),
            Vec3::new(-s, 0.0, s),
        ];
        let a = Accel::build(&[[p[0], p[2], p[1]], [p[0], p[3], p[2]]]);
        let d = -Vec3::new(0.0, 1.0, 0.0);
        assert!(d.x.is_sign_negative());
        let h = a
            .closest(Vec3::new(0.3, 5.0, 0.2), d, 0.0, f32::INFINITY)
            .expect("hit");
        assert_eq!(h.t, 5.0);
        assert!(a.occluded(Vec3::new(0.3, 5.0, 0.2), d, 0.0, 10.0));
    }

    #[test]
    fn empty_scene_hits_nothing() {
        let a = Accel::build(&[]);
        assert!(a.closest(Vec3::ZERO, Vec3::X, 0.0, 1.0).is_none());
        assert!(!a.occluded(Vec3::ZERO, Vec3::X, 0.0, 1.0));
    }
}
