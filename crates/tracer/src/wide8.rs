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
