//! Ray acceleration: an obvhs CWBVH (8-wide compressed BVH, SIMD traversal) over all world-space
//! triangles.
//!
//! obvhs reports primitives in BVH order; we keep the triangles reordered into that order (so the
//! intersection callback reads them sequentially) and map hits back to the input order through
//! `primitive_indices`. Barycentrics come from `RtTriangle::compute_barycentric` — in obvhs 0.4.0
//! `Triangle::compute_barycentric` returns values scaled by the triangle's doubled area.
//!
//! The traversal loop is obvhs' own (its exported `traverse!` macro: child order by ray octant,
//! a stack of node groups). It runs with one of three node tests ([`Kernel`]): obvhs' SSE test
//! in the x86-64 baseline build, the same compiled with AVX2/FMA/BMI/LZCNT, or our 8-wide AVX2
//! test (`wide8.rs`), chosen at run time (no global target-cpu flag); the default on CPUs with
//! those features also tests a node's leaf triangles eight at a time, and scenes of at most 64
//! triangles skip the hierarchy (every triangle tested, eight at a time). The BVH kernels compute
//! the same numbers, so images do not depend on them; the flat test finds the same hits except
//! at exact node boundaries, where the BVH's boxes can cull a hit ([`Kernel::Flat8V3`]).
//! `BTF_TRACE_NO_SIMD_DISPATCH` forces the baseline, `BTF_TRACE_KERNEL` names a kernel, for
//! measuring the difference.

use glam::{UVec2, Vec2, Vec3, Vec3A};
use obvhs::{
    BvhBuildParams,
    cwbvh::{CwBvh, builder::build_cwbvh_from_tris, node::CwBvhNode},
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

/// Which traversal kernel an [`Accel`] runs. All of them find the same hits (bit for bit); they
/// differ in speed only, and exist side by side so one benchmark run can compare them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// obvhs' traversal and node test, baseline x86-64 (SSE2) build.
    Baseline,
    /// obvhs' traversal and node test compiled with x86-64-v3 features (AVX2, FMA, BMI, LZCNT).
    ObvhsV3,
    /// obvhs' traversal order with our node test: all eight children of a CWBVH node in one
    /// AVX2 slab test (x86-64-v3 only).
    Wide8V3,
    /// [`Kernel::Wide8V3`] with the triangles a node's leaves reach tested eight at a time
    /// (SoA blocks in BVH order, `wide8::leaf_closest`) instead of one by one (x86-64-v3 only).
    Wide8LeafV3,
    /// No hierarchy: every triangle tested, eight at a time (the leaf test of
    /// [`Kernel::Wide8LeafV3`] over all blocks; x86-64-v3 only). The default for scenes of at most
    /// 64 triangles, where traversal costs more than the tests it saves. The same hits as the
    /// other kernels except where two triangles report exactly the same t (a point on an edge
    /// they share), where the lowest BVH index wins instead of the first in traversal order.
    Flat8V3,
}

impl Kernel {
    /// The fastest kernel this CPU runs, unless `BTF_TRACE_NO_SIMD_DISPATCH` forces the baseline
    /// (or `BTF_TRACE_KERNEL` = `baseline` | `obvhs-v3` | `wide8-v3` | `wide8-leaf-v3` names one,
    /// for measuring).
    pub fn detect() -> Kernel {
        Kernel::detect_for(usize::MAX)
    }

    /// [`Kernel::detect`] for a scene of `triangles` triangles: [`Kernel::Flat8V3`] when there are
    /// at most 64 (and `BTF_TRACE_KERNEL` = `flat8-v3` names it for any size).
    pub fn detect_for(triangles: usize) -> Kernel {
        if !has_x86_v3() || std::env::var_os("BTF_TRACE_NO_SIMD_DISPATCH").is_some() {
            return Kernel::Baseline;
        }
        match std::env::var("BTF_TRACE_KERNEL").as_deref() {
            Ok("baseline") => Kernel::Baseline,
            Ok("obvhs-v3") => Kernel::ObvhsV3,
            Ok("wide8-v3") => Kernel::Wide8V3,
            Ok("wide8-leaf-v3") => Kernel::Wide8LeafV3,
            Ok("flat8-v3") => Kernel::Flat8V3,
            _ if triangles <= crate::wide8::FLAT_MAX => Kernel::Flat8V3,
            _ => Kernel::Wide8LeafV3,
        }
    }
}

/// The BVH with its triangles in BVH order.
pub struct Accel {
    bvh: Option<CwBvh>,
    tris: Vec<RtTriangle>,
    /// `tris` eight to a block in SoA form, for [`Kernel::Wide8LeafV3`].
    blocks: Vec<crate::wide8::TriBlock>,
    /// `input_index[k]` = input-order index of `tris[k]`.
    input_index: Vec<u32>,
    kernel: Kernel,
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
                blocks: Vec::new(),
                input_index: Vec::new(),
                kernel: Kernel::Baseline,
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
        let tris: Vec<RtTriangle> = bvh
            .primitive_indices
            .iter()
            .map(|&i| RtTriangle::from(&ob[i as usize]))
            .collect();
        let input_index = bvh.primitive_indices.clone();
        Accel {
            bvh: Some(bvh),
            blocks: crate::wide8::tri_blocks(&tris),
            kernel: Kernel::detect_for(tris.len()),
            tris,
            input_index,
        }
    }

    /// The traversal kernel in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// Chooses the traversal kernel (for benchmarks and tests: every kernel finds the same hits).
    /// A kernel this CPU cannot run falls back to [`Kernel::Baseline`].
    pub fn set_kernel(&mut self, kernel: Kernel) {
        self.kernel = if kernel == Kernel::Baseline || has_x86_v3() {
            kernel
        } else {
            Kernel::Baseline
        };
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
    #[inline(always)]
    pub fn closest(&self, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let ray = Ray::new(origin.into(), canonical(dir), tmin, tmax);
        let found = dispatch!(
            self.kernel,
            closest_v3,
            closest_wide8,
            closest_wide8_leaf,
            closest_flat8,
            closest_generic,
            bvh,
            &self.tris,
            &self.blocks,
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
                    self.kernel,
                    occluded_v3,
                    occluded_wide8,
                    occluded_wide8_leaf,
                    occluded_flat8,
                    occluded_generic,
                    bvh,
                    &self.tris,
                    &self.blocks,
                    ray
                )
            }
        }
    }
}

/// Calls the kernel's function: an x86-64-v3 (AVX2, FMA, BMI, LZCNT) build only when the CPU has
/// those features (checked when the kernel is chosen), else the baseline build.
macro_rules! dispatch {
    ($kernel:expr, $v3:ident, $wide8:ident, $leaf:ident, $flat:ident, $base:ident, $bvh:expr,
     $tris:expr,
     $blocks:expr, $ray:expr) => {{
        #[cfg(target_arch = "x86_64")]
        {
            match $kernel {
                // SAFETY: the v3 kernels are chosen only when the CPU reported every feature
                // they enable (`Kernel::detect`, `Accel::set_kernel`).
                Kernel::Wide8LeafV3 => unsafe { $leaf($bvh, $blocks, $ray) },
                Kernel::Flat8V3 => unsafe { $flat($blocks, $tris.len(), $ray) },
                Kernel::Wide8V3 => unsafe { $wide8($bvh, $tris, $ray) },
                Kernel::ObvhsV3 => unsafe { $v3($bvh, $tris, $ray) },
                Kernel::Baseline => $base($bvh, $tris, $ray),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = ($kernel, $blocks);
            $base($bvh, $tris, $ray)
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
fn closest_body<N: NodeTest>(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> Option<(u32, f32)> {
    let mut traverse_ray = ray;
    let mut state = bvh.new_traversal(ray.direction);
    let mut node;
    let mut hit = RayHit::none();
    let mut test = N::new(&ray);
    obvhs::traverse!(
        bvh,
        node,
        state,
        test.hits(node, &traverse_ray, state.oct_inv4),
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
fn occluded_body<N: NodeTest>(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> bool {
    let mut state = bvh.new_traversal(ray.direction);
    let mut node;
    let mut occluded = false;
    let mut test = N::new(&ray);
    'outer: {
        obvhs::traverse!(bvh, node, state, test.hits(node, &ray, state.oct_inv4), {
            if tris[state.primitive_id as usize].intersect(&ray) < ray.tmax {
                occluded = true;
                break 'outer;
            }
        });
    }
    occluded
}

fn closest_generic(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> Option<(u32, f32)> {
    closest_body::<ObvhsNodeTest>(bvh, tris, ray)
}

fn occluded_generic(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> bool {
    occluded_body::<ObvhsNodeTest>(bvh, tris, ray)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
fn closest_v3(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> Option<(u32, f32)> {
    closest_body::<ObvhsNodeTest>(bvh, tris, ray)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
fn occluded_v3(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> bool {
    occluded_body::<ObvhsNodeTest>(bvh, tris, ray)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
fn closest_wide8(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> Option<(u32, f32)> {
    closest_body::<crate::wide8::Wide8NodeTest>(bvh, tris, ray)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
fn occluded_wide8(bvh: &CwBvh, tris: &[RtTriangle], ray: Ray) -> bool {
    occluded_body::<crate::wide8::Wide8NodeTest>(bvh, tris, ray)
}

/// Closest-hit traversal as [`closest_body`] with the 8-wide node test, each node's leaf
/// triangles tested together (`wide8::leaf_closest`, which keeps the scalar loop's order and
/// ties, so the same triangle and t bits come out).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
fn closest_wide8_leaf(
    bvh: &CwBvh,
    blocks: &[crate::wide8::TriBlock],
    ray: Ray,
) -> Option<(u32, f32)> {
    use crate::wide8::{Wide8NodeTest, leaf_closest};
    let mut traverse_ray = ray;
    let mut state = bvh.new_traversal(ray.direction);
    let mut node;
    let mut hit = u32::MAX;
    let mut test = Wide8NodeTest::new(&ray);
    obvhs::traverse!(
        bvh,
        node,
        state,
        test.hits(node, &traverse_ray, state.oct_inv4),
        {
            // The macro took the group's highest triangle off; test it with the rest at once.
            let bits =
                state.primitive_group.y | (1u32 << (state.primitive_id - state.primitive_group.x));
            state.primitive_group.y = 0;
            // SAFETY: AVX2 is enabled in this function.
            unsafe {
                leaf_closest(
                    blocks,
                    state.primitive_group.x,
                    bits,
                    &mut traverse_ray,
                    &mut hit,
                )
            };
        }
    );
    (hit != u32::MAX).then_some((hit, traverse_ray.tmax))
}

/// Any-hit traversal as [`occluded_body`] with the 8-wide node test and leaf test.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
fn occluded_wide8_leaf(bvh: &CwBvh, blocks: &[crate::wide8::TriBlock], ray: Ray) -> bool {
    use crate::wide8::{Wide8NodeTest, leaf_occluded};
    let mut state = bvh.new_traversal(ray.direction);
    let mut node;
    let mut occluded = false;
    let mut test = Wide8NodeTest::new(&ray);
    'outer: {
        obvhs::traverse!(bvh, node, state, test.hits(node, &ray, state.oct_inv4), {
            let bits =
                state.primitive_group.y | (1u32 << (state.primitive_id - state.primitive_group.x));
            state.primitive_group.y = 0;
            // SAFETY: AVX2 is enabled in this function.
            if unsafe { leaf_occluded(blocks, state.primitive_group.x, bits, &ray) } {
                occluded = true;
                break 'outer;
            }
        });
    }
    occluded
}

/// Closest hit over all triangles, no hierarchy ([`Kernel::Flat8V3`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
fn closest_flat8(blocks: &[crate::wide8::TriBlock], n: usize, ray: Ray) -> Option<(u32, f32)> {
    // SAFETY: AVX2 is enabled in this function.
    unsafe { crate::wide8::flat_closest(blocks, n, ray) }
}

/// Any hit over all triangles, no hierarchy ([`Kernel::Flat8V3`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
fn occluded_flat8(blocks: &[crate::wide8::TriBlock], n: usize, ray: Ray) -> bool {
    // SAFETY: AVX2 is enabled in this function.
    unsafe { crate::wide8::flat_occluded(blocks, n, &ray) }
}

/// A CWBVH node test: which children of a node the ray enters, as the hit mask obvhs'
/// `traverse!` expects (internal children in the top byte, leaf triangles in the low 24 bits).
pub(crate) trait NodeTest {
    /// Per-ray state, made once before traversal.
    fn new(ray: &Ray) -> Self;
    /// The hit mask of `node` for `ray` (whose `tmax` may have shrunk since [`NodeTest::new`]).
    fn hits(&mut self, node: &CwBvhNode, ray: &Ray, oct_inv4: u32) -> u32;
}

/// obvhs' own node test (SSE, four children at a time).
struct ObvhsNodeTest;

impl NodeTest for ObvhsNodeTest {
    #[inline(always)]
    fn new(_: &Ray) -> Self {
        ObvhsNodeTest
    }

    #[inline(always)]
    fn hits(&mut self, node: &CwBvhNode, ray: &Ray, oct_inv4: u32) -> u32 {
        node.intersect_ray(ray, oct_inv4)
    }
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

    /// Every kernel finds the same hits bit for bit (same triangle, same t bits, same occlusion),
    /// on random triangle soups and rays of random length, including axis-aligned directions.
    #[test]
    fn all_kernels_find_identical_hits() {
        let mut s = Sampler::new(23, 0, 0);
        let mut r3 = || Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - Vec3::ONE;
        let tris: Vec<[Vec3; 3]> = (0..2000)
            .map(|_| {
                let c = r3() * 3.0;
                [c + r3() * 0.2, c + r3() * 0.2, c + r3() * 0.2]
            })
            .collect();
        let mut accels = [
            Kernel::Baseline,
            Kernel::ObvhsV3,
            Kernel::Wide8V3,
            Kernel::Wide8LeafV3,
            Kernel::Flat8V3,
        ]
        .map(|k| {
            let mut a = Accel::build(&tris);
            a.set_kernel(k);
            a
        });
        if !has_x86_v3() {
            // Only the baseline runs here; the comparison is vacuous but must not fail.
            accels[1].set_kernel(Kernel::Baseline);
        }
        let mut hits = 0;
        for i in 0..4000 {
            let o = r3() * 4.0;
            let mut d = r3();
            if i % 7 == 0 {
                // Axis-aligned directions (zero components) exercise the inverse's clamping.
                d = Vec3::ZERO.with_x(d.x);
            }
            let d = d.normalize_or(Vec3::Y);
            let tmax = if i % 3 == 0 {
                2.0 * (i as f32 % 5.0)
            } else {
                f32::INFINITY
            };
            let want = accels[0].closest(o, d, 0.0, tmax);
            hits += want.is_some() as u32;
            for a in &accels[1..] {
                let got = a.closest(o, d, 0.0, tmax);
                match (got, want) {
                    (Some(g), Some(w)) => {
                        assert_eq!(g.triangle, w.triangle, "{:?}", a.kernel());
                        assert_eq!(g.t.to_bits(), w.t.to_bits());
                        assert_eq!(g.bary.x.to_bits(), w.bary.x.to_bits());
                        assert_eq!(g.bary.y.to_bits(), w.bary.y.to_bits());
                    }
                    (None, None) => {}
                    (g, w) => panic!("{:?}: {g:?} vs baseline {w:?}", a.kernel()),
                }
                assert_eq!(
                    a.occluded(o, d, 0.0, tmax),
                    accels[0].occluded(o, d, 0.0, tmax)
                );
            }
        }
        assert!(hits > 200, "too few hits to mean anything: {hits}");
    }

    /// Exact ties: a grid of unit quads (two triangles each) in a plane, rays aimed at points on
    /// the quads' diagonals and edges, where two or more triangles report the same t. Every
    /// kernel that traverses the BVH must pick the same triangle as the baseline's one-by-one
    /// loop; the flat kernel must find the same t (of a triangle through the same point).
    #[test]
    fn all_kernels_break_ties_alike() {
        let n = 6;
        let mut tris = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (x, z) = (i as f32, j as f32);
                let p = [
                    Vec3::new(x, 0.0, z),
                    Vec3::new(x + 1.0, 0.0, z),
                    Vec3::new(x + 1.0, 0.0, z + 1.0),
                    Vec3::new(x, 0.0, z + 1.0),
                ];
                tris.push([p[0], p[2], p[1]]);
                tris.push([p[0], p[3], p[2]]);
            }
        }
        let kernels = [
            Kernel::Baseline,
            Kernel::ObvhsV3,
            Kernel::Wide8V3,
            Kernel::Wide8LeafV3,
        ];
        let accels = kernels.map(|k| {
            let mut a = Accel::build(&tris);
            a.set_kernel(k);
            a
        });
        let mut flat = Accel::build(&tris);
        flat.set_kernel(Kernel::Flat8V3);
        let mut s = Sampler::new(5, 0, 0);
        for k in 0..4000 {
            // A point on a diagonal (x − ⌊x⌋ = z − ⌊z⌋), a quad edge or a vertex.
            let (i, j) = ((k % n) as f32, ((k / n) % n) as f32);
            let f = (s.next_u32() % 9) as f32 / 8.0;
            let target = match k % 3 {
                0 => Vec3::new(i + f, 0.0, j + f),
                1 => Vec3::new(i + f, 0.0, j),
                _ => Vec3::new(i, 0.0, j),
            };
            let o = Vec3::new(
                s.next_f32() * n as f32,
                1.0 + 4.0 * s.next_f32(),
                s.next_f32() * n as f32,
            );
            let d = (target - o).normalize();
            let want = accels[0].closest(o, d, 0.0, f32::INFINITY);
            let flat = flat.closest(o, d, 0.0, f32::INFINITY);
            // The BVH's boxes may cull a ray through exactly the boundary between two nodes
            // (a crack at a shared edge) where testing every triangle finds the hit: where the
            // BVH finds one, the flat test finds the same t.
            if want.is_some() {
                assert_eq!(flat.map(|h| h.t.to_bits()), want.map(|h| h.t.to_bits()));
            }
            if let (Some(f), Some(w)) = (flat, want) {
                let p = |h: Hit| {
                    let t = tris[h.triangle as usize];
                    t[0] * (1.0 - h.bary.x - h.bary.y) + t[1] * h.bary.x + t[2] * h.bary.y
                };
                assert!((p(f) - p(w)).length() < 1e-5);
            }
            for a in &accels[1..] {
                let got = a.closest(o, d, 0.0, f32::INFINITY);
                assert_eq!(
                    got.map(|h| (h.triangle, h.t.to_bits())),
                    want.map(|h| (h.triangle, h.t.to_bits())),
                    "{:?}",
                    a.kernel()
                );
            }
        }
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
