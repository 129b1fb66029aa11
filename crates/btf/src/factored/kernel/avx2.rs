//! AVX2 + FMA kernels, specialised at compile time to the number of 8-float blocks per channel
//! (`KB`, K ≤ 32), to how many channels each side stores (`AC`, `SC`: 3, or 1 when shared) and
//! to how each side holds its values (`A`, `S`: f32, or IEEE halves widened on load by F16C's
//! `vcvtph2ps`, exactly, before the same f32 arithmetic), so that the blended rows of a linear
//! model (up to 2 × 12 registers) stay in registers and the loops unroll; nothing is cleared or
//! stored per call. Handed out by [`select`] only after the CPU was found to have AVX2 and FMA,
//! and F16C for a half side.

use super::super::{Factors, LANES, Side};
use super::{DecodedFn, Kernels, LinearFn, LinearWeightsFn, portable};
use crate::directions::{Weights3, combine};
use glam::Vec3;
use std::arch::x86_64::*;

/// Most 8-float blocks a specialised kernel holds per side (3 channels × K = 32).
const MAX_BLOCKS: usize = 12;

/// Whether a specialised kernel exists for `kp` padded components.
pub(super) fn specialised(kp: usize) -> bool {
    kp.is_multiple_of(LANES) && (1..=MAX_BLOCKS / 3).contains(&(kp / LANES))
}

/// How a side's rows hold their values: f32, or u16 for IEEE halves.
trait Elem: Copy {
    /// Whether these are halves (read with F16C).
    const HALF: bool;

    /// The side's values, row-major; panics if the side holds the other type, so a kernel
    /// never reads one layout as the other.
    fn values(side: &Side) -> &[Self];

    /// The 8 values at `p` as f32, exactly.
    ///
    /// # Safety
    /// 8 values are readable at `p`, and the CPU has AVX2 (and F16C for halves).
    unsafe fn load8(p: *const Self) -> __m256;
}

impl Elem for f32 {
    const HALF: bool = false;

    #[inline(always)]
    fn values(side: &Side) -> &[f32] {
        side.data()
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn load8(p: *const f32) -> __m256 {
        // SAFETY: the caller's.
        unsafe { _mm256_loadu_ps(p) }
    }
}

impl Elem for u16 {
    const HALF: bool = true;

    #[inline(always)]
    fn values(side: &Side) -> &[u16] {
        side.halves()
    }

    #[inline]
    #[target_feature(enable = "avx2,fma,f16c")]
    unsafe fn load8(p: *const u16) -> __m256 {
        // SAFETY: the caller's (16 bytes readable).
        unsafe { _mm256_cvtph_ps(_mm_loadu_si128(p.cast())) }
    }
}

/// The kernels for `kp` padded components (AVX2 and FMA present, F16C too if either side is
/// half: `half` = [angular, spatial]).
pub(super) fn select(
    kp: usize,
    angular_shared: bool,
    spatial_shared: bool,
    half: [bool; 2],
) -> Kernels {
    macro_rules! pick {
        ($($kb:literal),*) => {
            match (kp / LANES, angular_shared, spatial_shared) {
                $(
                    ($kb, false, false) => Some(by_layout::<$kb, 3, 3>(half)),
                    ($kb, true, false) => Some(by_layout::<$kb, 1, 3>(half)),
                    ($kb, false, true) => Some(by_layout::<$kb, 3, 1>(half)),
                    ($kb, true, true) => Some(by_layout::<$kb, 1, 1>(half)),
                )*
                _ => None,
            }
        };
    }
    let picked = if specialised(kp) {
        pick!(1, 2, 3, 4)
    } else {
        None
    };
    match picked {
        Some((linear, linear_weights, decoded)) => Kernels {
            linear,
            linear_weights,
            decoded,
            name: if half[0] || half[1] {
                "avx2+fma+f16c"
            } else {
                "avx2+fma"
            },
        },
        None => {
            // Half sides exist only for the specialised sizes (`Kernels::half_supported`).
            assert!(half == [false; 2], "factored BTF: half rows of K = {kp}");
            Kernels {
                linear: linear_any_entry,
                linear_weights: linear_weights_any_entry,
                decoded: decoded_any_entry,
                name: "avx2+fma (generic K)",
            }
        }
    }
}

fn by_layout<const KB: usize, const AC: usize, const SC: usize>(
    half: [bool; 2],
) -> (LinearFn, LinearWeightsFn, DecodedFn) {
    match half {
        [false, false] => entries::<KB, AC, SC, f32, f32>(),
        [true, false] => entries::<KB, AC, SC, u16, f32>(),
        [false, true] => entries::<KB, AC, SC, f32, u16>(),
        [true, true] => entries::<KB, AC, SC, u16, u16>(),
    }
}

fn entries<const KB: usize, const AC: usize, const SC: usize, A: Elem, S: Elem>()
-> (LinearFn, LinearWeightsFn, DecodedFn) {
    (
        linear_entry::<KB, AC, SC, A, S>,
        linear_weights_entry::<KB, AC, SC, A, S>,
        decoded_entry::<KB, AC, SC, A, S>,
    )
}

/// The plain function a [`Kernels`] entry points at, for a kernel body generic over the layout:
/// it calls the body through a wrapper compiled with AVX2 + FMA, or with F16C too when either
/// side is half (the body is inlined into the wrapper, and the loads' conversions with it).
macro_rules! entry {
    ($entry:ident => $body:ident($($arg:ident: $ty:ty),*) -> $ret:ty) => {
        fn $entry<const KB: usize, const AC: usize, const SC: usize, A: Elem, S: Elem>(
            $($arg: $ty),*
        ) -> $ret {
            #[target_feature(enable = "avx2,fma")]
            fn plain<const KB: usize, const AC: usize, const SC: usize, A: Elem, S: Elem>(
                $($arg: $ty),*
            ) -> $ret {
                $body::<KB, AC, SC, A, S>($($arg),*)
            }
            #[target_feature(enable = "avx2,fma,f16c")]
            fn half<const KB: usize, const AC: usize, const SC: usize, A: Elem, S: Elem>(
                $($arg: $ty),*
            ) -> $ret {
                $body::<KB, AC, SC, A, S>($($arg),*)
            }
            if A::HALF || S::HALF {
                // SAFETY: `select` hands out a half layout only for sides made by
                // `Side::to_half`, which `Factors::pack_half` calls only after
                // `Kernels::half_supported` detected AVX2, FMA and F16C (and `Kernels::select`
                // checks it again).
                unsafe { half::<KB, AC, SC, A, S>($($arg),*) }
            } else {
                // SAFETY: `select` hands this out only after detecting AVX2 and FMA.
                unsafe { plain::<KB, AC, SC, A, S>($($arg),*) }
            }
        }
    };
}

entry!(linear_entry => linear(
    f: &Factors, pairs: &[(u32, u32, f32)], texels: &[(u32, u32); 4], b: &[f32; 4]
) -> ([f32; 3], f32));
entry!(linear_weights_entry => linear_weights(
    f: &Factors, lights: &Weights3, views: &Weights3, texels: &[(u32, u32); 4], b: &[f32; 4]
) -> ([f32; 3], f32));
entry!(decoded_entry => decoded(
    f: &Factors, pairs: &[(u32, u32, f32)], texels: &[(u32, u32); 4], b: &[f32; 4]
) -> Vec3);

fn linear_weights_any_entry(
    f: &Factors,
    lights: &Weights3,
    views: &Weights3,
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> ([f32; 3], f32) {
    let (pairs, n) = combine(lights, views);
    // SAFETY: `select` hands this out only after detecting AVX2 and FMA.
    unsafe { linear_any(f, &pairs[..n], texels, b) }
}

fn linear_any_entry(
    f: &Factors,
    pairs: &[(u32, u32, f32)],
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> ([f32; 3], f32) {
    // SAFETY: as in `linear_weights_any_entry`.
    unsafe { linear_any(f, pairs, texels, b) }
}

fn decoded_any_entry(
    f: &Factors,
    pairs: &[(u32, u32, f32)],
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> Vec3 {
    // SAFETY: as in `linear_weights_any_entry`.
    unsafe { decoded_any(f, pairs, texels, b) }
}

/// The portable loops, vectorised by the compiler for AVX2 (K > 32).
#[target_feature(enable = "avx2,fma")]
fn linear_any(
    f: &Factors,
    pairs: &[(u32, u32, f32)],
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> ([f32; 3], f32) {
    portable::linear(f, pairs, texels, b)
}

/// As [`linear_any`] for logarithmic models.
#[target_feature(enable = "avx2,fma")]
fn decoded_any(
    f: &Factors,
    pairs: &[(u32, u32, f32)],
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> Vec3 {
    portable::decoded(f, pairs, texels, b)
}

/// Block index of channel `ch` on a side storing `c` channels of `KB` blocks each.
#[inline(always)]
const fn block<const KB: usize>(c: usize, ch: usize) -> usize {
    if c == 3 { ch * KB } else { 0 }
}

/// `acc[j] += w · row[j]` for the first `blocks` 8-value blocks of the row at `p`: one FMA
/// per block, in block order (what every linear kernel does per blended row, so that they
/// blend alike to the bit).
///
/// # Safety
/// `blocks · 8` values are readable at `p`; the CPU has what `E::load8` needs.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn accumulate<E: Elem>(acc: &mut [__m256; MAX_BLOCKS], blocks: usize, w: f32, p: *const E) {
    let w = _mm256_set1_ps(w);
    for (j, acc) in acc.iter_mut().enumerate().take(blocks) {
        // SAFETY: within the `blocks · 8` values (the caller's).
        let v = unsafe { E::load8(p.add(j * LANES)) };
        *acc = _mm256_fmadd_ps(w, v, *acc);
    }
}

/// Prefetches every line of the four spatial rows (`linear`'s and `linear_weights`' first step).
#[inline(always)]
fn prefetch_rows<const KB: usize, const SC: usize, S>(srows: &[*const S; 4]) {
    for &p in srows {
        prefetch_row(p, SC * KB * LANES);
    }
}

/// The four spatial rows blended by the tap weights `b`, in tap order from zero: the spatial
/// half of `linear` and `linear_weights`. Always inlined, so without a `target_feature` of its
/// own (the two may not be combined): it runs in its caller's.
///
/// # Safety
/// Each row holds ≥ `SC·KB·8` values; the CPU has AVX2, FMA and what `S::load8` needs.
#[inline(always)]
unsafe fn blend_spatial<const KB: usize, const SC: usize, S: Elem>(
    srows: &[*const S; 4],
    b: &[f32; 4],
) -> [__m256; MAX_BLOCKS] {
    // SAFETY: AVX is the caller's.
    let mut acc = [unsafe { _mm256_setzero_ps() }; MAX_BLOCKS];
    for (&p, &bw) in srows.iter().zip(b) {
        // SAFETY: the row and the CPU features are the caller's.
        unsafe { accumulate(&mut acc, SC * KB, bw, p) };
    }
    acc
}

/// The per-channel dot products of the blended angular and spatial rows: per channel one
/// product and `KB − 1` FMAs over its blocks, then the lane sum.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn channel_dots<const KB: usize, const AC: usize, const SC: usize>(
    acc_a: &[__m256; MAX_BLOCKS],
    acc_s: &[__m256; MAX_BLOCKS],
) -> [f32; 3] {
    let mut c = [0f32; 3];
    for (ch, out) in c.iter_mut().enumerate() {
        let (ai, si) = (block::<KB>(AC, ch), block::<KB>(SC, ch));
        let mut d = _mm256_mul_ps(acc_a[ai], acc_s[si]);
        for j in 1..KB {
            d = _mm256_fmadd_ps(acc_a[ai + j], acc_s[si + j], d);
        }
        *out = hsum(d);
    }
    c
}

/// Blend the angular rows by the pair weights and the spatial rows by the tap weights in
/// registers, then one dot product per channel.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn linear<const KB: usize, const AC: usize, const SC: usize, A: Elem, S: Elem>(
    f: &Factors,
    pairs: &[(u32, u32, f32)],
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> ([f32; 3], f32) {
    const { assert!(KB * 3 <= MAX_BLOCKS && (AC == 1 || AC == 3) && (SC == 1 || SC == 3)) };
    let (a_base, sa) = (A::values(&f.angular).as_ptr(), f.angular.stride);
    let (s_base, ss) = (S::values(&f.spatial).as_ptr(), f.spatial.stride);
    debug_assert!(AC * KB * LANES <= sa && SC * KB * LANES <= ss);
    // Every row's address first, and a prefetch of all their lines, so that the (up to 13)
    // rows' cache misses overlap instead of queueing behind each other's arithmetic.
    // SAFETY: `spatial_row` wraps into [0, width·height) = the side's rows, and a row holds
    // `stride` ≥ SC·KB·LANES values.
    let srows = texels.map(|(x, y)| unsafe { s_base.add(f.spatial_row(x, y) * ss) });
    let mut arows = [(a_base, 0f32); 9];
    let mut wsum = 0.0f32;
    for (slot, &(l, v, w)) in arows.iter_mut().zip(pairs) {
        let w = f.pair_weight(l, w);
        wsum += w;
        // SAFETY: `angular_row` checks the row is in range; a row holds ≥ AC·KB·LANES values.
        *slot = (unsafe { a_base.add(f.angular_row(l, v) * sa) }, w);
    }
    let n = pairs.len().min(9);
    prefetch_rows::<KB, SC, S>(&srows);
    for &(p, _) in &arows[..n] {
        prefetch_row(p, AC * KB * LANES);
    }
    // SAFETY: within the rows (above); the CPU features are the caller's.
    let acc_s = unsafe { blend_spatial::<KB, SC, S>(&srows, b) };
    let mut acc_a = [_mm256_setzero_ps(); MAX_BLOCKS];
    for &(p, w) in &arows[..n] {
        // SAFETY: as above.
        unsafe { accumulate(&mut acc_a, AC * KB, w, p) };
    }
    (channel_dots::<KB, AC, SC>(&acc_a, &acc_s), wsum)
}

/// [`linear`] over the pairs [`combine`] makes of `lights` × `views`, without making them (nor
/// an array of row addresses): the same pairs in the same order, the same weights and the same
/// fused multiply-adds per accumulator, so the same value to the bit.
///
/// Straight-line code over all 9 (light, view) slots, light-major: a slot that `combine` drops
/// (either weight ≤ 0) reads pair (0, 0)'s row with weight +0 instead of being skipped, so no
/// loop, branch or compacted list is kept (branches, loops and their spills were half of the
/// kernel's instructions). The value is unchanged to the bit: the accumulators start at +0 and
/// can never be −0 (an exact zero sum rounds to +0, and no product of a weight and a finite
/// factor underflows), so `fma(+0, v, acc)` = `acc`; `wsum + 0` likewise. No prefetches: in
/// straight-line code every row's loads are independent and issue at once, so their misses
/// overlap anyway (and the compiler sank the prefetches below the loads). The spatial rows are
/// blended channel by channel and dotted at once, which keeps the values in registers.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn linear_weights<const KB: usize, const AC: usize, const SC: usize, A: Elem, S: Elem>(
    f: &Factors,
    lights: &Weights3,
    views: &Weights3,
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> ([f32; 3], f32) {
    const { assert!(KB * 3 <= MAX_BLOCKS && (AC == 1 || AC == 3) && (SC == 1 || SC == 3)) };
    let (a_base, sa) = (A::values(&f.angular).as_ptr(), f.angular.stride);
    let (s_base, ss) = (S::values(&f.spatial).as_ptr(), f.spatial.stride);
    debug_assert!(AC * KB * LANES <= sa && SC * KB * LANES <= ss);
    // The pairs `combine` makes: the lights of weight > 0 (not ≤ 0), each with the views of
    // weight > 0, light-major. Unused entries stand for index 0.
    let [(l0, lw0), (l1, lw1), (l2, lw2)] = *lights;
    let [(v0, vw0), (v1, vw1), (v2, vw2)] = *views;
    let (lu, vu) = (
        [used(lw0), used(lw1), used(lw2)],
        [used(vw0), used(vw1), used(vw2)],
    );
    let (lw, vw) = ([lw0, lw1, lw2], [vw0, vw1, vw2]);
    let pick = |u: bool, i: u32| if u { i as usize } else { 0 };
    let l = [pick(lu[0], l0), pick(lu[1], l1), pick(lu[2], l2)];
    let v = [pick(vu[0], v0), pick(vu[1], v1), pick(vu[2], v2)];
    // Every pair's row in range ([`Factors::angular_row`]'s check, made once): every light
    // below the light count, and the largest light with the largest view below the row count.
    let nl = f.lights;
    let (lmax, vmax) = (l[0].max(l[1]).max(l[2]), v[0].max(v[1]).max(v[2]));
    assert!(
        lmax < nl && lmax + nl * vmax < f.angular.rows(),
        "factored BTF: pairs of lights {lights:?} and views {views:?} out of range"
    );
    // The cosine of each used light when the data lack it ([`Factors::pair_weight`]), else 1.
    let lc = match f.cos_light.as_deref() {
        Some(c) => [
            if lu[0] { c[l[0]] } else { 1.0 },
            if lu[1] { c[l[1]] } else { 1.0 },
            if lu[2] { c[l[2]] } else { 1.0 },
        ],
        None => [1.0; 3],
    };
    // Slot (i, j): its row offset (floats) and weight, (w_l·w_v)·cos θ_l as `combine` and
    // `pair_weight` make it (× 1 exactly when the data hold the cosine); row 0 and +0 unused.
    let mut off = [0usize; 9];
    let mut w = [0f32; 9];
    for i in 0..3 {
        for j in 0..3 {
            let on = lu[i] & vu[j];
            off[3 * i + j] = if on { (l[i] + nl * v[j]) * sa } else { 0 };
            w[3 * i + j] = if on { lw[i] * vw[j] * lc[i] } else { 0.0 };
        }
    }
    // SAFETY: `spatial_row` wraps into [0, width·height) = the side's rows, and a row holds
    // `stride` ≥ SC·KB·LANES values.
    macro_rules! srow {
        ($t:literal) => {
            unsafe { s_base.add(f.spatial_row(texels[$t].0, texels[$t].1) * ss) }
        };
    }
    let srows = [srow!(0), srow!(1), srow!(2), srow!(3)];
    let mut wsum = 0.0f32;
    let mut acc_a = [_mm256_setzero_ps(); MAX_BLOCKS];
    for (&o, &w) in off.iter().zip(&w) {
        wsum += w;
        // SAFETY: the row is in range (checked above) and holds ≥ AC·KB·LANES values; the
        // CPU features are the caller's.
        unsafe { accumulate(&mut acc_a, AC * KB, w, a_base.add(o)) };
    }
    // SAFETY: within the rows (above); the CPU features are the caller's.
    let c = unsafe { spatial_dots::<KB, AC, SC, S>(&acc_a, &srows, b) };
    (c, wsum)
}

/// [`channel_dots`] of the blended angular rows `acc_a` with the four spatial rows blended by
/// `b`, blending each channel's spatial blocks just before its dot product (a shared spatial
/// side once): the same FMAs per block as [`blend_spatial`], in tap order, so the same value
/// to the bit, with at most `KB` spatial blocks live instead of `SC·KB`.
///
/// # Safety
/// Each row holds ≥ `SC·KB·8` values; the CPU has AVX2, FMA and what `S::load8` needs.
#[inline(always)]
unsafe fn spatial_dots<const KB: usize, const AC: usize, const SC: usize, S: Elem>(
    acc_a: &[__m256; MAX_BLOCKS],
    srows: &[*const S; 4],
    b: &[f32; 4],
) -> [f32; 3] {
    // SAFETY: AVX is the caller's.
    let zero = unsafe { _mm256_setzero_ps() };
    let blend = |first: usize| {
        let mut s = [zero; MAX_BLOCKS / 3];
        for (&p, &bw) in srows.iter().zip(b) {
            // SAFETY: AVX is the caller's.
            let bw = unsafe { _mm256_set1_ps(bw) };
            for (j, s) in s.iter_mut().enumerate().take(KB) {
                // SAFETY: within the row (the caller's), as are the CPU features.
                unsafe { *s = _mm256_fmadd_ps(bw, S::load8(p.add((first + j) * LANES)), *s) };
            }
        }
        s
    };
    let shared = if SC == 1 {
        blend(0)
    } else {
        [zero; MAX_BLOCKS / 3]
    };
    let mut c = [0f32; 3];
    for (ch, out) in c.iter_mut().enumerate() {
        let s = if SC == 1 { shared } else { blend(ch * KB) };
        let ai = block::<KB>(AC, ch);
        // SAFETY: AVX and FMA are the caller's.
        unsafe {
            let mut d = _mm256_mul_ps(acc_a[ai], s[0]);
            for j in 1..KB {
                d = _mm256_fmadd_ps(acc_a[ai + j], s[j], d);
            }
            *out = hsum(d);
        }
    }
    c
}

/// Every (pair, tap) product's channels from one angular row held in registers against the four
/// spatial rows, decoded and blended (logarithmic models).
#[inline]
#[target_feature(enable = "avx2,fma")]
fn decoded<const KB: usize, const AC: usize, const SC: usize, A: Elem, S: Elem>(
    f: &Factors,
    pairs: &[(u32, u32, f32)],
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> Vec3 {
    const { assert!(KB * 3 <= MAX_BLOCKS && (AC == 1 || AC == 3) && (SC == 1 || SC == 3)) };
    let (a_base, sa) = (A::values(&f.angular).as_ptr(), f.angular.stride);
    let (s_base, ss) = (S::values(&f.spatial).as_ptr(), f.spatial.stride);
    debug_assert!(AC * KB * LANES <= sa && SC * KB * LANES <= ss);
    // SAFETY: as in `linear`.
    let rows = texels.map(|(x, y)| unsafe { s_base.add(f.spatial_row(x, y) * ss) });
    let mut acc = Vec3::ZERO;
    for &(l, v, w) in pairs {
        let w = f.pair_weight(l, w);
        // SAFETY: as in `linear`.
        let p = unsafe { a_base.add(f.angular_row(l, v) * sa) };
        let mut a = [_mm256_setzero_ps(); MAX_BLOCKS];
        for (j, r) in a.iter_mut().enumerate().take(AC * KB) {
            // SAFETY: within the row; the CPU features are the caller's.
            *r = unsafe { A::load8(p.add(j * LANES)) };
        }
        let mut sums = [[0f32; 4]; 3];
        for (ch, sum) in sums.iter_mut().enumerate() {
            let (ai, si) = (block::<KB>(AC, ch), block::<KB>(SC, ch));
            let mut d = [_mm256_setzero_ps(); 4];
            for (dt, &row) in d.iter_mut().zip(&rows) {
                for j in 0..KB {
                    // SAFETY: within the row; the CPU features are the caller's.
                    let s = unsafe { S::load8(row.add((si + j) * LANES)) };
                    *dt = _mm256_fmadd_ps(a[ai + j], s, *dt);
                }
            }
            *sum = hsum4(d);
        }
        for (t, &bw) in b.iter().enumerate() {
            let c = [sums[0][t], sums[1][t], sums[2][t]];
            acc += (w * bw) * Vec3::from(f.model.decode(c));
        }
    }
    acc
}

/// Whether [`combine`] keeps a weight: it drops those ≤ 0 (so a NaN is kept).
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn used(w: f32) -> bool {
    !(w <= 0.0)
}

/// Asks for the cache lines of the `n` values at `p` (a hint: nothing is read): one per 64
/// bytes from `p`, a count known at compile time. That covers the row when it starts on a line
/// (f32 sides), and on half sides, whose rows start on a line or half-way (rows of whole
/// [`HALF_STEP`](super::super::HALF_STEP)s), for every specialised size: a row of more than 32
/// bytes that starts half-way has a length ≡ 16 or 32 mod 64 (checked in debug builds).
#[inline(always)]
fn prefetch_row<E>(p: *const E, n: usize) {
    let bytes = n * size_of::<E>();
    debug_assert!(
        (p as usize % 64 + bytes).div_ceil(64) <= bytes.div_ceil(64),
        "row at {p:?} of {bytes} bytes"
    );
    for line in 0..bytes.div_ceil(64) {
        crate::slice::prefetch_line(p as usize + 64 * line);
    }
}

/// The sum of the 8 lanes.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn hsum(v: __m256) -> f32 {
    let s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
    let s = _mm_add_ps(s, _mm_movehl_ps(s, s));
    let s = _mm_add_ss(s, _mm_shuffle_ps::<0b01>(s, s));
    _mm_cvtss_f32(s)
}

/// The lane sums of four vectors.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn hsum4(d: [__m256; 4]) -> [f32; 4] {
    let h = _mm256_hadd_ps(_mm256_hadd_ps(d[0], d[1]), _mm256_hadd_ps(d[2], d[3]));
    let s = _mm_add_ps(_mm256_castps256_ps128(h), _mm256_extractf128_ps::<1>(h));
    let mut out = [0f32; 4];
    // SAFETY: `out` holds the 4 floats stored.
    unsafe { _mm_storeu_ps(out.as_mut_ptr(), s) };
    out
}
