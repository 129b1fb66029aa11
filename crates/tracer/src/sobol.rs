//! Owen-scrambled Sobol points in Morton (Z) order over the image: the low-discrepancy sampler.
//!
//! The idea is that of pbrt-v4's `ZSobolSampler` (Ahmed & Wonka, "Screen-Space Blue-Noise Diffusion
//! of Monte Carlo Sampling Error via Hierarchical Ordering of Pixels", 2020): all samples of all
//! pixels form one long (0, 2)-sequence in two dimensions (Sobol dimensions 0 and 1), indexed by
//! the pixel's Morton code followed by the sample number. Each base-4 digit of the pixel part is
//! permuted by one of the 24 permutations of {0, 1, 2, 3}, chosen by a hash of the digits above it
//! (once per sample: pbrt-v4 repeats this per dimension, which here cost more than the rays of a
//! small scene), and the sample number is shuffled per dimension by a nested (Owen) permutation of
//! its bits, so every dimension sees the pixel's samples in another order while each pixel's first
//! 2^j samples stay a stratified (0, j, 2)-net and neighbouring pixels together form larger nets.
//! The values are Owen-scrambled with a per-dimension seed (the hash of Laine & Karras as improved
//! by Burley, "Practical Hash-based Owen Scrambling", 2020).
//!
//! The index depends only on (full-image pixel, sample index) and the scrambles only on (seed,
//! dimension), so a sample's numbers never depend on thread, tile or crop. Each call to
//! [`ZSobolSampler::next_f32`] or [`ZSobolSampler::next_2d`] uses the next dimension.

use crate::sampler::mix64;
use glam::Vec2;

/// Generator matrix columns of Sobol dimension 1 (primitive polynomial x + 1): the direction
/// numbers v₁ = ½, v_k = v_{k−1} ⊕ v_{k−1}/2, as 32-bit fixed point.
const SOBOL_1: [u32; 32] = {
    let mut c = [0u32; 32];
    let mut v = 1u32 << 31;
    let mut i = 0;
    while i < 32 {
        c[i] = v;
        v ^= v >> 1;
        i += 1;
    }
    c
};

/// [`SOBOL_1`] as four byte-indexed tables: the matrix is linear over GF(2), so the value of an
/// index is the XOR of the values of its four bytes.
const SOBOL_1_BYTES: [[u32; 256]; 4] = {
    let mut t = [[0u32; 256]; 4];
    let mut b = 0;
    while b < 4 {
        let mut v = 0;
        while v < 256 {
            let mut x = 0u32;
            let mut bit = 0;
            while bit < 8 {
                if v & (1 << bit) != 0 {
                    x ^= SOBOL_1[8 * b + bit];
                }
                bit += 1;
            }
            t[b][v] = x;
            v += 1;
        }
        b += 1;
    }
    t
};

/// The 24 permutations of {0, 1, 2, 3}, each packed as four 2-bit entries.
const PERMUTATIONS: [u8; 24] = {
    let mut out = [0u8; 24];
    let mut n = 0;
    let mut a = 0u8;
    while a < 4 {
        let mut b = 0u8;
        while b < 4 {
            let mut c = 0u8;
            while c < 4 {
                if a != b && a != c && b != c {
                    let d = 6 - a - b - c;
                    out[n] = a | (b << 2) | (c << 4) | (d << 6);
                    n += 1;
                }
                c += 1;
            }
            b += 1;
        }
        a += 1;
    }
    out
};

/// Sobol dimension 0 (the van der Corput sequence in base 2) of index `a`, as 32-bit fixed point.
#[inline]
pub fn sobol_0(a: u32) -> u32 {
    a.reverse_bits()
}

/// Sobol dimension 1 of index `a`, as 32-bit fixed point.
#[inline]
pub fn sobol_1(a: u32) -> u32 {
    let t = &SOBOL_1_BYTES;
    t[0][(a & 255) as usize]
        ^ t[1][((a >> 8) & 255) as usize]
        ^ t[2][((a >> 16) & 255) as usize]
        ^ t[3][(a >> 24) as usize]
}

/// A nested uniform (Owen) scramble of the 32-bit fixed-point value `v`: each bit is flipped by a
/// hash of `seed` and the bits above it, so stratification in every dyadic interval is kept.
#[inline]
pub fn owen_scramble(v: u32, seed: u32) -> u32 {
    // Operating on the reversed value, multiplication and addition carry only from lower to higher
    // bits, i.e. from more to less significant bits of `v`: exactly the dependence Owen requires.
    let mut x = v.reverse_bits();
    x ^= x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x.reverse_bits()
}

/// Interleaves the bits of `x` and `y` (x in the even bits).
#[inline]
fn morton2(x: u32, y: u32) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut v = v as u64;
        v = (v | (v << 16)) & 0x0000_ffff_0000_ffff;
        v = (v | (v << 8)) & 0x00ff_00ff_00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333_3333_3333;
        v = (v | (v << 1)) & 0x5555_5555_5555_5555;
        v
    }
    spread(x) | (spread(y) << 1)
}

/// 24 bits in [0, 1) from 32-bit fixed point (so 1.0 is never returned).
#[inline]
fn to_f32(v: u32) -> f32 {
    (v >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// What every [`ZSobolSampler`] of a render shares: the seed and the index layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ZSobolLayout {
    seed: u64,
    log2_spp: u32,
    base4_digits: u32,
}

impl ZSobolLayout {
    /// The layout of a `width × height` image (the full image, also when only a crop of it is
    /// rendered) at `spp` samples per pixel.
    pub fn new(seed: u64, width: u32, height: u32, spp: u32) -> ZSobolLayout {
        let log2_spp = spp.max(1).next_power_of_two().trailing_zeros();
        let res = width
            .max(height)
            .max(1)
            .next_power_of_two()
            .trailing_zeros();
        ZSobolLayout {
            seed,
            log2_spp,
            base4_digits: res,
        }
    }

    /// The sampler of sample `sample` of full-image pixel (`x`, `y`).
    pub fn sampler(&self, x: u32, y: u32, sample: u32) -> ZSobolSampler {
        self.pixel(x, y).sampler(sample)
    }

    /// What the samplers of full-image pixel (`x`, `y`) share, worked out once for all its samples.
    pub fn pixel(&self, x: u32, y: u32) -> ZSobolPixel {
        let morton = morton2(x, y);
        let key = mix64(self.seed ^ 0x243f_6a88_85a3_08d3);
        // The pixel's digits, each permuted by a hash of the digits above it (and the seed).
        let mut pixel = 0u64;
        let mut i = self.base4_digits;
        while i > 0 {
            i -= 1;
            let shift = 2 * i;
            let digit = (morton >> shift) & 3;
            let higher = morton >> (shift + 2);
            let p = ((mix64(higher ^ key) >> 24) % 24) as usize;
            pixel |= (((PERMUTATIONS[p] >> (2 * digit)) & 3) as u64) << shift;
        }
        ZSobolPixel {
            seed: self.seed,
            log2_spp: self.log2_spp,
            pixel: pixel << self.log2_spp,
            pixel_key: mix64(pixel ^ key) as u32,
        }
    }
}

/// The part of a pixel's samplers that does not depend on the sample number (the permuted Morton
/// index costs one hash per base-4 digit: paid once per pixel, not per sample).
#[derive(Clone, Copy, Debug)]
pub struct ZSobolPixel {
    seed: u64,
    log2_spp: u32,
    pixel: u64,
    pixel_key: u32,
}

impl ZSobolPixel {
    /// The sampler of sample `sample` of this pixel.
    #[inline]
    pub fn sampler(&self, sample: u32) -> ZSobolSampler {
        let mask = (1u64 << self.log2_spp) - 1;
        ZSobolSampler {
            seed: self.seed,
            log2_spp: self.log2_spp,
            pixel: self.pixel,
            pixel_key: self.pixel_key,
            sample: sample as u64 & mask,
            dimension: 0,
        }
    }
}

/// The sampler of one camera sample (see the module documentation).
#[derive(Clone, Debug)]
pub struct ZSobolSampler {
    seed: u64,
    log2_spp: u32,
    /// The permuted pixel part of the Sobol index, shifted above the sample bits.
    pixel: u64,
    pixel_key: u32,
    sample: u64,
    dimension: u32,
}

impl ZSobolSampler {
    /// The Sobol index of the current dimension and the dimension's scramble seeds: the pixel part
    /// and the sample number under a nested permutation drawn for (pixel, dimension).
    #[inline]
    fn index_and_seeds(&self) -> (u32, u32, u32) {
        let h = mix64(self.seed ^ (self.dimension as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        let k = self.log2_spp;
        let sample = if k == 0 {
            0
        } else {
            // Owen-scrambling the sample number's top-aligned bits permutes it so that the
            // samples sharing their higher bits stay together (nested), as a net needs.
            let s = (self.sample as u32) << (32 - k);
            (owen_scramble(s, (h >> 32) as u32 ^ self.pixel_key) >> (32 - k)) as u64
        };
        let index = (self.pixel | sample) as u32;
        let s0 = h as u32;
        let s1 = mix64(h) as u32;
        (index, s0, s1)
    }

    /// A number in [0, 1) as 32-bit fixed point.
    #[inline]
    pub fn next_uniform_u32(&mut self) -> u32 {
        let (index, s0, _) = self.index_and_seeds();
        self.dimension += 1;
        owen_scramble(sobol_0(index), s0)
    }

    /// A number in [0, 1).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        to_f32(self.next_uniform_u32())
    }

    /// A point in [0, 1)².
    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        let (index, s0, s1) = self.index_and_seeds();
        self.dimension += 2;
        Vec2::new(
            to_f32(owen_scramble(sobol_0(index), s0)),
            to_f32(owen_scramble(sobol_1(index), s1)),
        )
    }

    /// 32 bits for uses that need an integer (stochastic choices made elsewhere): a hash of the
    /// sample and the dimension, not a Sobol value.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let h =
            mix64((self.pixel | self.sample) ^ mix64(self.seed ^ ((self.dimension as u64) << 40)));
        self.dimension += 1;
        h as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sobol_1_tables_match_the_matrix() {
        let mut r = crate::sampler::Sampler::new(4, 0, 0);
        for _ in 0..1000 {
            let a = r.next_u32();
            let mut v = 0u32;
            for (i, c) in SOBOL_1.iter().enumerate() {
                if a & (1 << i) != 0 {
                    v ^= c;
                }
            }
            assert_eq!(sobol_1(a), v);
        }
    }

    #[test]
    fn permutations_are_the_24_distinct_ones() {
        let mut seen = std::collections::HashSet::new();
        for &p in &PERMUTATIONS {
            let mut used = [false; 4];
            for k in 0..4 {
                used[((p >> (2 * k)) & 3) as usize] = true;
            }
            assert!(used.iter().all(|&u| u), "{p:08b} is not a permutation");
            seen.insert(p);
        }
        assert_eq!(seen.len(), 24);
    }

    /// The first 2^m Sobol points (dimensions 0, 1) are a (0, m, 2)-net: every elementary dyadic
    /// box of area 2^-m holds exactly one point, before and after Owen scrambling.
    #[test]
    fn sobol_2d_is_a_0_m_2_net() {
        for m in 0..=10u32 {
            let n = 1u32 << m;
            for (s0, s1) in [(0, 0), (0x1234_5678, 0x9abc_def0)] {
                for a in 0..=m {
                    let b = m - a;
                    let mut count = vec![0u32; n as usize];
                    for i in 0..n {
                        let x = owen_scramble(sobol_0(i), s0) as u64;
                        let y = owen_scramble(sobol_1(i), s1) as u64;
                        let cx = if a == 0 { 0 } else { x >> (32 - a) };
                        let cy = if b == 0 { 0 } else { y >> (32 - b) };
                        count[(cx * (1 << b) + cy) as usize] += 1;
                    }
                    assert!(count.iter().all(|&c| c == 1), "m {m} a {a} seeds {s0:x}");
                }
            }
        }
    }

    /// Owen scrambling keeps dyadic intervals: values sharing their top k bits still do.
    #[test]
    fn owen_scramble_is_nested() {
        let mut r = crate::sampler::Sampler::new(3, 0, 0);
        for _ in 0..2000 {
            let (a, b, seed) = (r.next_u32(), r.next_u32(), r.next_u32());
            let common = (a ^ b).leading_zeros();
            let (sa, sb) = (owen_scramble(a, seed), owen_scramble(b, seed));
            assert_eq!((sa ^ sb).leading_zeros(), common, "{a:x} {b:x}");
        }
    }

    /// Each pixel's 2^k samples in one dimension pair are stratified: one per 1/2^k interval in 1-D.
    #[test]
    fn pixel_samples_are_stratified_in_every_dimension() {
        let spp = 16u32;
        let layout = ZSobolLayout::new(9, 37, 21, spp);
        for (x, y) in [(0, 0), (5, 3), (36, 20)] {
            let mut pts: Vec<Vec<f32>> = vec![Vec::new(); 12];
            for s in 0..spp {
                let mut z = layout.sampler(x, y, s);
                for d in 0..4 {
                    let p = z.next_2d();
                    pts[3 * d].push(p.x);
                    pts[3 * d + 1].push(p.y);
                    pts[3 * d + 2].push(z.next_f32());
                }
            }
            for v in &pts {
                let mut cells = vec![0; spp as usize];
                for &u in v {
                    assert!((0.0..1.0).contains(&u));
                    cells[(u * spp as f32) as usize] += 1;
                }
                assert!(cells.iter().all(|&c| c == 1), "pixel ({x},{y}): {v:?}");
            }
        }
    }

    /// Warnock's closed form of the L2 star discrepancy of points in [0, 1)².
    fn l2_star(p: &[Vec2]) -> f64 {
        let n = p.len() as f64;
        let mut a = 0.0f64;
        let mut b = 0.0f64;
        for (i, pi) in p.iter().enumerate() {
            let (xi, yi) = (pi.x as f64, pi.y as f64);
            a += (1.0 - xi * xi) * (1.0 - yi * yi);
            for pj in &p[..i] {
                b += 2.0 * (1.0 - xi.max(pj.x as f64)) * (1.0 - yi.max(pj.y as f64));
            }
            b += (1.0 - xi) * (1.0 - yi);
        }
        (1.0 / 9.0 - a / (2.0 * n) + b / (n * n)).max(0.0).sqrt()
    }

    /// A pixel's first 2^k samples (in a late dimension pair too) have an L2 star discrepancy far
    /// below that of independent points, whose expectation is sqrt((1/4 − 1/9)/N), and falling
    /// about as 1/N rather than 1/√N.
    #[test]
    fn star_discrepancy_far_below_random() {
        let mut rng = crate::sampler::Sampler::new(1, 2, 3);
        for k in [4u32, 6, 8, 10] {
            let n = 1usize << k;
            let layout = ZSobolLayout::new(rng.next_u32() as u64, 64, 64, n as u32);
            for skip in [0usize, 7] {
                let pts: Vec<Vec2> = (0..n as u32)
                    .map(|s| {
                        let mut z = layout.sampler(13, 42, s);
                        for _ in 0..skip {
                            z.next_2d();
                        }
                        z.next_2d()
                    })
                    .collect();
                let random: Vec<Vec2> = (0..n).map(|_| rng.next_2d()).collect();
                let (d, dr) = (l2_star(&pts), l2_star(&random));
                let expected_random = ((0.25 - 1.0 / 9.0) / n as f64).sqrt();
                // (0, k, 2)-nets reach O(log N / N), independent points O(1/√N): ask for half of
                // random at N = 16 and a margin that grows as √N / log N.
                let bound = 0.6 * expected_random * (16.0 / n as f64).sqrt() * (k as f64 / 4.0);
                assert!(
                    d < bound,
                    "N {n}, dimension pair {skip}: {d:.2e} vs random {dr:.2e} (bound {bound:.2e})"
                );
            }
        }
    }
}
