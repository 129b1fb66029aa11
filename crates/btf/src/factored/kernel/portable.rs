//! The portable kernels: plain loops over 8-float chunks that any target vectorises, and the
//! reference the specialised kernels are tested against.

use super::super::{Factors, HALF_MAX, Side, axpy, dot};
use crate::directions::{Weights3, combine};
use glam::Vec3;

/// Blend buffers up to this many floats live on the stack.
const STACK: usize = 3 * 64;

/// Blend the angular rows by the pair weights and the spatial rows by the tap weights, then one
/// dot product per channel.
#[inline(always)]
pub(crate) fn linear(
    f: &Factors,
    pairs: &[(u32, u32, f32)],
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> ([f32; 3], f32) {
    let (sa, ss) = (f.angular.stride, f.spatial.stride);
    if sa <= STACK && ss <= STACK {
        let mut a = [0f32; STACK];
        let mut s = [0f32; STACK];
        blend(f, pairs, texels, b, &mut a[..sa], &mut s[..ss])
    } else {
        let mut a = vec![0f32; sa];
        let mut s = vec![0f32; ss];
        blend(f, pairs, texels, b, &mut a, &mut s)
    }
}

/// [`linear`] over the pairs of `lights` × `views`.
#[inline(always)]
pub(crate) fn linear_weights(
    f: &Factors,
    lights: &Weights3,
    views: &Weights3,
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> ([f32; 3], f32) {
    let (pairs, n) = combine(lights, views);
    linear(f, &pairs[..n], texels, b)
}

#[inline(always)]
fn blend(
    f: &Factors,
    pairs: &[(u32, u32, f32)],
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
    a: &mut [f32],
    s: &mut [f32],
) -> ([f32; 3], f32) {
    let mut wsum = 0.0f32;
    for &(l, v, w) in pairs {
        let w = f.pair_weight(l, w);
        wsum += w;
        axpy_row(a, w, &f.angular, f.angular_row(l, v));
    }
    for (&(x, y), &bw) in texels.iter().zip(b) {
        axpy_row(s, bw, &f.spatial, f.spatial_row(x, y));
    }
    let kp = f.kp;
    let mut c = [0f32; 3];
    for (ch, out) in c.iter_mut().enumerate() {
        let ao = f.angular.offset[ch];
        let so = f.spatial.offset[ch];
        *out = dot(&a[ao..ao + kp], &s[so..so + kp]);
    }
    (c, wsum)
}

/// `y += w · row r of the side`: an f32 row read in place; a half row (only where the
/// specialised kernels serve it, so reached through [`Factors::eval_portable`]) widened first.
#[inline(always)]
fn axpy_row(y: &mut [f32], w: f32, side: &Side, r: usize) {
    if side.is_half() {
        let mut buf = [0f32; HALF_MAX];
        axpy(y, w, side.row_f32(r, &mut buf));
    } else {
        axpy(y, w, side.row(r));
    }
}

/// Decode every (pair, tap) product, then blend (logarithmic colour models).
#[inline(always)]
pub(crate) fn decoded(
    f: &Factors,
    pairs: &[(u32, u32, f32)],
    texels: &[(u32, u32); 4],
    b: &[f32; 4],
) -> Vec3 {
    let rows = texels.map(|(x, y)| f.spatial_row(x, y));
    let mut acc = Vec3::ZERO;
    for &(l, v, w) in pairs {
        let w = f.pair_weight(l, w);
        let ar = f.angular_row(l, v);
        for (&sr, &bw) in rows.iter().zip(b) {
            acc += (w * bw) * Vec3::from(f.texel_rows(ar, sr));
        }
    }
    acc
}
