//! Small synthetic inputs for the roller tests.
#![allow(dead_code)]

pub mod motifs;

use roller::FeatureImage;
use roller::hash::mix64;

/// Uniform noise in [0, 1) from a hash.
pub fn noise(seed: u64, k: u64) -> f32 {
    (mix64(seed ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15)) >> 40) as f32 / (1u64 << 24) as f32
}

/// A random `p × p` cell of `c` channels repeated over `w × h`: exactly periodic with period p.
pub fn periodic_features(w: usize, h: usize, p: usize, c: usize, seed: u64) -> FeatureImage {
    let mut data = Vec::with_capacity(w * h * c);
    for y in 0..h {
        for x in 0..w {
            for ch in 0..c {
                data.push(noise(seed, (((y % p) * p + x % p) * c + ch) as u64));
            }
        }
    }
    FeatureImage::new(w, h, c, data).unwrap()
}

/// A stationary smooth-ish random field: a few random plane waves per channel (wavelengths
/// 6–20 texels, random directions) plus 5 % texel noise.
pub fn smooth_field(w: usize, h: usize, c: usize, seed: u64) -> Vec<f32> {
    field(w, h, c, seed, 6.0, 20.0)
}

/// Plane waves with wavelengths in `shortest..longest` texels plus texel noise.
pub fn field(w: usize, h: usize, c: usize, seed: u64, shortest: f32, longest: f32) -> Vec<f32> {
    let waves: Vec<[f32; 4]> = (0..6 * c as u64)
        .map(|k| {
            let wavelength = shortest + (longest - shortest) * noise(seed, 4 * k);
            let angle = std::f32::consts::TAU * noise(seed, 4 * k + 1);
            let phase = std::f32::consts::TAU * noise(seed, 4 * k + 2);
            let amp = 0.5 + noise(seed, 4 * k + 3);
            let f = std::f32::consts::TAU / wavelength;
            [f * angle.cos(), f * angle.sin(), phase, amp]
        })
        .collect();
    let mut data = Vec::with_capacity(w * h * c);
    for y in 0..h {
        for x in 0..w {
            for ch in 0..c {
                let mut v = 0.0;
                for wv in &waves[6 * ch..6 * ch + 6] {
                    v += wv[3] * (wv[0] * x as f32 + wv[1] * y as f32 + wv[2]).sin();
                }
                v += 0.3 * noise(seed ^ 0xabc, ((y * w + x) * c + ch) as u64);
                data.push(v);
            }
        }
    }
    data
}

/// [`smooth_field`] as a feature image.
pub fn smooth_features(w: usize, h: usize, c: usize, seed: u64) -> FeatureImage {
    FeatureImage::new(w, h, c, smooth_field(w, h, c, seed)).unwrap()
}

/// `count` positive RGB slices of one smooth texture under different affine "lighting".
pub fn smooth_slices(w: usize, h: usize, count: usize, seed: u64) -> Vec<Vec<[f32; 3]>> {
    slices_of(&smooth_field(w, h, 3, seed), count, seed)
}

/// `count` slices of a fine texture (wavelengths 3–8 texels), so that any tile-sized region
/// is representative of the whole sample.
pub fn fine_slices(w: usize, h: usize, count: usize, seed: u64) -> Vec<Vec<[f32; 3]>> {
    slices_of(&field(w, h, 3, seed, 3.0, 8.0), count, seed)
}

fn slices_of(base: &[f32], count: usize, seed: u64) -> Vec<Vec<[f32; 3]>> {
    (0..count)
        .map(|k| {
            let gain = 0.2 + noise(seed, 1000 + k as u64);
            let tint = [
                noise(seed, 2000 + k as u64),
                noise(seed, 3000 + k as u64),
                0.5,
            ];
            base.chunks(3)
                .map(|t| {
                    [
                        (gain * (4.0 + t[0]) * (0.5 + tint[0])).max(0.0),
                        (gain * (4.0 + t[1]) * (0.5 + tint[1])).max(0.0),
                        (gain * (4.0 + 0.5 * t[0] + 0.5 * t[2]) * tint[2]).max(0.0),
                    ]
                })
                .collect()
        })
        .collect()
}

/// Squared distance between feature vectors of two sample texels.
pub fn d2(f: &FeatureImage, a: (u32, u32), b: (u32, u32)) -> f32 {
    f.distance2((a.0 as usize, a.1 as usize), (b.0 as usize, b.1 as usize))
}

/// A tiny synthetic BTF: a bumpy weave (period 12.3 texels, jittered) shaded Lambert +
/// Blinn–Phong under `count` light directions spread over the hemisphere (frontal view).
pub fn shaded_slices(w: usize, h: usize, count: usize, seed: u64) -> Vec<Vec<[f32; 3]>> {
    let height = |x: usize, y: usize| -> f32 {
        let period = 12.3f32;
        let (fx, fy) = (x as f32 / period, y as f32 / period);
        let (cx, cy) = (fx.floor() as i64, fy.floor() as i64);
        let (ux, uy) = (fx - cx as f32, fy - cy as f32);
        let warp = (std::f32::consts::PI * ux).sin();
        let weft = (std::f32::consts::PI * uy).sin();
        let over = (cx + cy).rem_euclid(2) == 0;
        let jitter = 0.3
            * noise(
                seed,
                (cx.rem_euclid(1 << 16) as u64) << 16 | cy.rem_euclid(1 << 16) as u64,
            );
        let base = if over {
            warp * (0.6 + 0.4 * weft)
        } else {
            weft * (0.6 + 0.4 * warp)
        };
        2.0 * (base + jitter + 0.1 * noise(seed ^ 5, (y * w + x) as u64))
    };
    let hs: Vec<f32> = (0..w * h).map(|p| height(p % w, p / w)).collect();
    (0..count)
        .map(|k| {
            let theta = (10.0 + 60.0 * (k as f32 + 0.5) / count as f32).to_radians();
            let phi = 2.399_963 * k as f32;
            let l = [
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            ];
            let hv = {
                let s = [l[0], l[1], l[2] + 1.0];
                let n = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
                [s[0] / n, s[1] / n, s[2] / n]
            };
            (0..w * h)
                .map(|p| {
                    let (x, y) = (p % w, p / w);
                    let gx = hs[y * w + (x + 1).min(w - 1)] - hs[y * w + x.saturating_sub(1)];
                    let gy = hs[(y + 1).min(h - 1) * w + x] - hs[y.saturating_sub(1) * w + x];
                    let len = (gx * gx + gy * gy + 1.0).sqrt();
                    let n = [-gx / len, -gy / len, 1.0 / len];
                    let ndl = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0);
                    let ndh = (n[0] * hv[0] + n[1] * hv[1] + n[2] * hv[2]).max(0.0);
                    let spec = 0.4 * ndh.powi(24);
                    [0.6 * ndl + spec, 0.4 * ndl + spec, 0.25 * ndl + spec]
                })
                .collect()
        })
        .collect()
}
