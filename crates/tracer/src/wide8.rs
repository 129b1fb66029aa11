//! An AVX2 node test for obvhs' CWBVH: the slabs of all eight children of a compressed node in one
//! pass of 8-wide arithmetic, where obvhs' own test (SSE) does two passes of four and builds each
//! pass's quantized planes from four scalar byte loads.
//!
//! A CWBVH node stores each child's box as bytes on a per-node grid (origin `p`, power-of-two
//! scale `2^e` per axis); the ray is moved into the grid instead of the planes out of it. The
//! eight `child_min_x` bytes (and the seven other plane rows) sit next to each other in the node,
//! so one 64-bit load and one widening conversion give the eight planes of a row. Which row is the
//! near plane of an axis depends only on the sign of the ray's direction: the row offsets are
//! chosen once per ray, so the node test itself has no selects.
//!
//! The arithmetic is obvhs' operation for operation (multiply then add, never fused; the same
//! order of max/min and the same constant lower bound), so both tests give the same hit masks bit
//! for bit, and images do not change with the kernel.

use crate::accel::NodeTest;
use glam::Vec3A;
use obvhs::{cwbvh::node::CwBvhNode, ray::Ray};
use std::arch::x86_64::*;
use std::mem::offset_of;

/// obvhs' lower bound on a child's entry distance (its `node::EPSILON`, crate-private there).
const NODE_T_MIN: f32 = 0.0001;

/// Per-ray state of the 8-wide node test: byte offsets in a [`CwBvhNode`] of each axis' near and
/// far plane rows.
pub(crate) struct Wide8NodeTest {
    near: [usize; 3],
    far: [usize; 3],
}

impl NodeTest for Wide8NodeTest {
    #[inline(always)]
    fn new(ray: &Ray) -> Self {
        let rows = [
            (
                offset_of!(CwBvhNode, child_min_x),
                offset_of!(CwBvhNode, child_max_x),
            ),
            (
                offset_of!(CwBvhNode, child_min_y),
                offset_of!(CwBvhNode, child_max_y),
            ),
            (
                offset_of!(CwBvhNode, child_min_z),
                offset_of!(CwBvhNode, child_max_z),
            ),
        ];
        let d = ray.direction.to_array();
        // As obvhs: a negative direction component enters a box through its max plane.
        let pick = |a: usize| {
            if d[a] < 0.0 {
                (rows[a].1, rows[a].0)
            } else {
                rows[a]
            }
        };
        let (x, y, z) = (pick(0), pick(1), pick(2));
        Wide8NodeTest {
            near: [x.0, y.0, z.0],
            far: [x.1, y.1, z.1],
        }
    }

    /// Must only run inside an x86-64-v3 (`avx2`) function; `accel` calls it from those only.
    #[inline(always)]
    fn hits(&mut self, node: &CwBvhNode, ray: &Ray, oct_inv4: u32) -> u32 {
        let adj_dir = node.compute_extent() * ray.inv_direction;
        let adj_org = (Vec3A::from(node.p) - ray.origin) * ray.inv_direction;
        let (child_bits8, bit_index8) = node.get_child_and_index_bits(oct_inv4);
        let base = (node as *const CwBvhNode).cast::<u8>();
        // SAFETY: every offset is that of an `[u8; 8]` field of `node`, so each 8-byte read is in
        // bounds; the AVX2 intrinsics run only on CPUs that have AVX2 (see above).
        unsafe {
            let row = |off: usize| {
                let bytes = _mm_loadl_epi64(base.add(off).cast::<__m128i>());
                _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(bytes))
            };
            let slab = |off: usize, dir: f32, org: f32| {
                _mm256_add_ps(
                    _mm256_mul_ps(row(off), _mm256_set1_ps(dir)),
                    _mm256_set1_ps(org),
                )
            };
            let tmin_x = slab(self.near[0], adj_dir.x, adj_org.x);
            let tmax_x = slab(self.far[0], adj_dir.x, adj_org.x);
            let tmin_y = slab(self.near[1], adj_dir.y, adj_org.y);
            let tmax_y = slab(self.far[1], adj_dir.y, adj_org.y);
            let tmin_z = slab(self.near[2], adj_dir.z, adj_org.z);
            let tmax_z = slab(self.far[2], adj_dir.z, adj_org.z);
            let tmin = _mm256_max_ps(tmin_x, _mm256_max_ps(tmin_y, tmin_z));
            let tmax = _mm256_min_ps(tmax_x, _mm256_min_ps(tmax_y, tmax_z));
            let tmin = _mm256_max_ps(tmin, _mm256_set1_ps(NODE_T_MIN));
            let tmax = _mm256_min_ps(tmax, _mm256_set1_ps(ray.tmax));
            let entered = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(tmin, tmax));
            // Each entered child contributes its bits shifted to its slot; no branch per child.
            let bits = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(child_bits8 as i64));
            let index = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(bit_index8 as i64));
            let mask = _mm256_and_si256(_mm256_sllv_epi32(bits, index), entered);
            let m = _mm_or_si128(
                _mm256_castsi256_si128(mask),
                _mm256_extracti128_si256::<1>(mask),
            );
            let m = _mm_or_si128(m, _mm_shuffle_epi32::<0b01_00_11_10>(m));
            let m = _mm_or_si128(m, _mm_shuffle_epi32::<0b10_11_00_01>(m));
            _mm_cvtsi128_si32(m) as u32
        }
    }
}

/// The triangles of an [`crate::accel::Accel`] in BVH order, eight to a block in SoA form, for
/// [`leaf_closest`] and [`leaf_occluded`]: a node's leaf triangles are consecutive in BVH order,
/// so one block load covers up to eight of them.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
pub(crate) struct TriBlock {
    /// v0.xyz, e1.xyz, e2.xyz, ng.xyz of obvhs' `RtTriangle` (e1 = v0 − v1, e2 = v2 − v0,
    /// ng = e1 × e2), one row of eight lanes each.
    rows: [[f32; 8]; 12],
}

/// The blocks of `tris` (the last one padded with zero triangles, which are never tested).
pub(crate) fn tri_blocks(tris: &[obvhs::rt_triangle::RtTriangle]) -> Vec<TriBlock> {
    let mut blocks = vec![TriBlock::default(); tris.len().div_ceil(8)];
    for (i, t) in tris.iter().enumerate() {
        let b = &mut blocks[i / 8].rows;
        let lane = i % 8;
        for (k, v) in [t.v0, t.e1, t.e2, t.ng].iter().enumerate() {
            b[3 * k][lane] = v.x;
            b[3 * k + 1][lane] = v.y;
            b[3 * k + 2][lane] = v.z;
        }
    }
    blocks
}

/// obvhs' `RtTriangle::intersect` on the eight triangles of a block, lane for lane the same
/// operations in the same order (glam's SSE cross and dot products: products then differences,
/// dots summed as (x + y) + z; no fused operations), so each lane's t is the scalar test's bit
/// for bit. Returns the t of each lane and the mask of lanes whose t lies in [tmin, tmax].
///
/// Must only run inside an x86-64-v3 (`avx2`) function.
#[inline(always)]
unsafe fn block_test(block: &TriBlock, ray: &Ray) -> (__m256, u32) {
    // SAFETY (whole body): aligned loads of `block`'s 32-byte-aligned rows; AVX2 is present
    // (the caller's contract).
    unsafe {
        let row = |k: usize| _mm256_load_ps(block.rows[k].as_ptr());
        let o = ray.origin;
        let d = ray.direction;
        let (dx, dy, dz) = (
            _mm256_set1_ps(d.x),
            _mm256_set1_ps(d.y),
            _mm256_set1_ps(d.z),
        );
        let mul = |a, b| _mm256_mul_ps(a, b);
        let add = |a, b| _mm256_add_ps(a, b);
        let sub = |a, b| _mm256_sub_ps(a, b);
        // c = v0 − origin
        let cx = sub(row(0), _mm256_set1_ps(o.x));
        let cy = sub(row(1), _mm256_set1_ps(o.y));
        let cz = sub(row(2), _mm256_set1_ps(o.z));
        // r = d × c (glam: x = d.y·c.z − c.y·d.z, y = d.z·c.x − c.z·d.x, z = d.x·c.y − c.x·d.y)
        let rx = sub(mul(dy, cz), mul(cy, dz));
        let ry = sub(mul(dz, cx), mul(cz, dx));
        let rz = sub(mul(dx, cy), mul(cx, dy));
        let (ngx, ngy, ngz) = (row(9), row(10), row(11));
        // inv_det = 1 / ng·d
        let den = add(add(mul(ngx, dx), mul(ngy, dy)), mul(ngz, dz));
        let inv_det = _mm256_div_ps(_mm256_set1_ps(1.0), den);
        let u = mul(
            add(add(mul(rx, row(6)), mul(ry, row(7))), mul(rz, row(8))),
            inv_det,
        );
        let v = mul(
            add(add(mul(rx, row(3)), mul(ry, row(4))), mul(rz, row(5))),
            inv_det,
        );
        let w = sub(sub(_mm256_set1_ps(1.0), u), v);
        // obvhs: valid = inv_det != 0 && sign bit of (u | v | w) clear.
        let signs = _mm256_or_ps(_mm256_or_ps(u, v), w);
        let nonzero = _mm256_cmp_ps::<_CMP_NEQ_UQ>(inv_det, _mm256_setzero_ps());
        let t = mul(add(add(mul(ngx, cx), mul(ngy, cy)), mul(ngz, cz)), inv_det);
        let in_range = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GE_OQ>(t, _mm256_set1_ps(ray.tmin)),
            _mm256_cmp_ps::<_CMP_LE_OQ>(t, _mm256_set1_ps(ray.tmax)),
        );
        let ok = _mm256_and_ps(nonzero, in_range);
        let mask = _mm256_movemask_ps(ok) as u32 & !(_mm256_movemask_ps(signs) as u32);
        (t, mask)
    }
}

/// `t` with the lanes not set in `valid` made +inf, and its minimum broadcast to every lane.
///
/// Must only run inside an x86-64-v3 (`avx2`) function.
#[inline(always)]
unsafe fn nearest_lane(t: __m256, valid: u32) -> (__m256, __m256) {
    // SAFETY: AVX2 per the contract.
    unsafe {
        // Lane j's mask bit moved to its sign bit, which is what blendv reads.
        let lane_mask = _mm256_castsi256_ps(_mm256_sllv_epi32(
            _mm256_set1_epi32(valid as i32),
            _mm256_setr_epi32(31, 30, 29, 28, 27, 26, 25, 24),
        ));
        let t = _mm256_blendv_ps(_mm256_set1_ps(f32::INFINITY), t, lane_mask);
        let m = _mm256_min_ps(t, _mm256_permute2f128_ps::<1>(t, t));
        let m = _mm256_min_ps(m, _mm256_shuffle_ps::<0b01_00_11_10>(m, m));
        let m = _mm256_min_ps(m, _mm256_shuffle_ps::<0b10_11_00_01>(m, m));
        (t, m)
    }
}

/// The lanes of block `b` that hold one of the `n` triangles (the last block may be partial).
#[inline(always)]
fn live_lanes(b: usize, n: usize) -> u32 {
    if (b + 1) * 8 <= n {
        0xff
    } else {
        (1u32 << (n - b * 8)) - 1
    }
}

/// Where a node's leaf triangles (`base + i` for each set bit i of `bits`, 24 bits) fall in the
/// blocks: the first block's index, and a mask whose bit 8k + j is lane j of that block + k.
#[inline(always)]
fn blocks_of(base: u32, bits: u32) -> (u32, u64) {
    (base / 8, (bits as u64) << (base % 8))
}

/// Closest hit among a node's leaf triangles (`base + i` for the set bits i of `bits`), in the
/// order obvhs' traversal tests them one by one (highest bit first, a hit replacing the current
/// one only when strictly nearer): so the same triangle wins as in the scalar loop, ties included.
/// Updates `ray.tmax` and `hit`.
///
/// Must only run inside an x86-64-v3 (`avx2`) function.
#[inline(always)]
pub(crate) unsafe fn leaf_closest(
    blocks: &[TriBlock],
    base: u32,
    bits: u32,
    ray: &mut Ray,
    hit: &mut u32,
) {
    let (first_block, mut lanes) = blocks_of(base, bits);
    while lanes != 0 {
        let top = 63 - lanes.leading_zeros();
        let k = top / 8;
        let chunk = ((lanes >> (8 * k)) & 0xff) as u32;
        lanes &= !(0xffu64 << (8 * k));
        // SAFETY: `base + i` indexes a triangle, so its block exists; AVX2 per the contract.
        unsafe {
            let block = blocks.get_unchecked((first_block + k) as usize);
            let (t, valid) = block_test(block, ray);
            let valid = valid & chunk;
            if valid == 0 {
                continue;
            }
            let (t, m) = nearest_lane(t, valid);
            let t_min = _mm256_cvtss_f32(m);
            if t_min < ray.tmax {
                let at_min = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_EQ_OQ>(t, m)) as u32 & valid;
                let lane = 31 - at_min.leading_zeros();
                *hit = (first_block + k) * 8 + lane;
                ray.tmax = t_min;
            }
        }
    }
}

/// Whether any of a node's leaf triangles (`base + i` for the set bits i of `bits`) lies on the
/// ray with t in [tmin, tmax): obvhs' any-hit test, eight triangles at a time.
///
/// Must only run inside an x86-64-v3 (`avx2`) function.
#[inline(always)]
pub(crate) unsafe fn leaf_occluded(blocks: &[TriBlock], base: u32, bits: u32, ray: &Ray) -> bool {
    let (first_block, mut lanes) = blocks_of(base, bits);
    while lanes != 0 {
        let k = lanes.trailing_zeros() / 8;
        let chunk = ((lanes >> (8 * k)) & 0xff) as u32;
        lanes &= !(0xffu64 << (8 * k));
        // SAFETY: as in `leaf_closest`.
        unsafe {
            let block = blocks.get_unchecked((first_block + k) as usize);
            let (t, valid) = block_test(block, ray);
            let below =
                _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(t, _mm256_set1_ps(ray.tmax))) as u32;
            if valid & chunk & below != 0 {
                return true;
            }
        }
    }
    false
}

/// Closest hit among all `n` triangles of `blocks`, eight at a time, no hierarchy: for scenes
/// so small that traversing the BVH costs more than testing everything ([`FLAT_MAX`]). Each
/// lane's t is obvhs' scalar test's bit for bit; of hits at exactly the same t the lowest BVH
/// index wins (the hierarchy's traversal order would pick by ray octant: both are the same
/// point on two triangles that touch there).
///
/// Must only run inside an x86-64-v3 (`avx2`) function.
#[inline(always)]
pub(crate) unsafe fn flat_closest(blocks: &[TriBlock], n: usize, ray: Ray) -> Option<(u32, f32)> {
    let mut ray = ray;
    let mut hit = u32::MAX;
    for (b, block) in blocks.iter().enumerate() {
        let live = live_lanes(b, n);
        // SAFETY: AVX2 per the contract.
        unsafe {
            let (t, valid) = block_test(block, &ray);
            let valid = valid & live;
            if valid == 0 {
                continue;
            }
            let (t, m) = nearest_lane(t, valid);
            let t_min = _mm256_cvtss_f32(m);
            if t_min < ray.tmax {
                let at_min = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_EQ_OQ>(t, m)) as u32 & valid;
                hit = b as u32 * 8 + at_min.trailing_zeros();
                ray.tmax = t_min;
            }
        }
    }
    (hit != u32::MAX).then_some((hit, ray.tmax))
}

/// Whether any of all `n` triangles of `blocks` lies on the ray with t in [tmin, tmax).
///
/// Must only run inside an x86-64-v3 (`avx2`) function.
#[inline(always)]
pub(crate) unsafe fn flat_occluded(blocks: &[TriBlock], n: usize, ray: &Ray) -> bool {
    for (b, block) in blocks.iter().enumerate() {
        let live = live_lanes(b, n);
        // SAFETY: AVX2 per the contract.
        unsafe {
            let (t, valid) = block_test(block, ray);
            let below =
                _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(t, _mm256_set1_ps(ray.tmax))) as u32;
            if valid & live & below != 0 {
                return true;
            }
        }
    }
    false
}

/// Scenes of at most this many triangles are tested whole ([`flat_closest`]) rather than
/// traversed, with [`crate::accel::Kernel::Wide8LeafV3`].
pub(crate) const FLAT_MAX: usize = 64;
