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
//! by Burley, "Practical Hash-based Owen Scrambling", 2020). Both permutations work on
//! bit-reversed values, where that hash is nested, so a 2-D draw costs three reversals and no
//! hash (the dimension's seeds are a table entry XOR the render's key). Dimensions from
//! [`SOBOL_DIMENSIONS`] on are independent hashed numbers.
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

/// [`SOBOL_1_BYTES`] with every value bit-reversed: the scramble works on reversed values, and
/// reversal is linear over GF(2), so the reversed value of an index is the XOR of these.
const SOBOL_1_REV_BYTES: [[u32; 256]; 4] = {
    let mut t = [[0u32; 256]; 4];
    let mut b = 0;
    while b < 4 {
        let mut v = 0;
        while v < 256 {
            t[b][v] = SOBOL_1_BYTES[b][v].reverse_bits();
            v += 1;
        }
        b += 1;
    }
    t
};

/// Sobol dimension 1 of index `a`, bit-reversed (`sobol_1(a).reverse_bits()`).
#[inline]
fn sobol_1_reversed(a: u32) -> u32 {
    let t = &SOBOL_1_REV_BYTES;
    t[0][(a & 255) as usize]
        ^ t[1][((a >> 8) & 255) as usize]
        ^ t[2][((a >> 16) & 255) as usize]
        ^ t[3][(a >> 24) as usize]
}

/// The Laine–Karras permutation (Burley's constants) of a bit-reversed value: bit i of the result
/// depends only on bits 0..=i of `x` and the seed, and the map is a bijection of the low i + 1
/// bits for every i. `owen_scramble(v, s) == laine_karras(v.reverse_bits(), s).reverse_bits()`.
#[inline]
fn laine_karras(mut x: u32, seed: u32) -> u32 {
    x ^= x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x
}

/// Sobol dimensions per camera sample; later ones are independent hashed numbers. Each bounce of
/// the integrator draws 7 dimensions (light choice 1, light point 2, BSDF direction 2, lobe and
/// roulette 2; the environment 2 more when there is one) after the camera's 2, so this covers
/// the camera and about four bounces, where stratification pays; deeper vertices carry little of
/// the error and a hash costs a fraction of a scrambled Sobol point.
pub const SOBOL_DIMENSIONS: u32 = 32;

/// A multiplier of the golden ratio's fraction, to spread small integers over 64 bits.
const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;

/// A fixed random 64-bit value per Sobol dimension, XORed with the render's key for that
/// dimension's scramble seeds: a load instead of a hash per draw.
const DIMENSION_HASHES: [u64; SOBOL_DIMENSIONS as usize] = {
    let mut t = [0u64; SOBOL_DIMENSIONS as usize];
    let mut d = 0;
    while d < SOBOL_DIMENSIONS as usize {
        // SplitMix64's output function (as `mix64`), written out for const evaluation.
        let mut z = (d as u64 + 1).wrapping_mul(GOLDEN);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        t[d] = z ^ (z >> 31);
        d += 1;
    }
    t
};

/// What every [`ZSobolSampler`] of a render shares: the seed and the index layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ZSobolLayout {
    seed: u64,
    log2_spp: u32,
    base4_digits: u32,
    /// `mix64` of the seed for the pixel digits' permutations (worked out once, not per pixel).
    pixel_key: u64,
    /// `mix64` of the seed for the dimensions' scramble seeds.
    dimension_key: u64,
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
            pixel_key: mix64(seed ^ 0x243f_6a88_85a3_08d3),
            dimension_key: mix64(seed ^ 0x1319_8a2e_0370_7344),
        }
    }

    /// The sampler of sample `sample` of full-image pixel (`x`, `y`).
    pub fn sampler(&self, x: u32, y: u32, sample: u32) -> ZSobolSampler {
        self.pixel(x, y).sampler(sample)
    }

    /// What the samplers of full-image pixel (`x`, `y`) share, worked out once for all its samples.
    pub fn pixel(&self, x: u32, y: u32) -> ZSobolPixel {
        let morton = morton2(x, y);
        let key = self.pixel_key;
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
        let k = self.log2_spp;
        ZSobolPixel {
            dimension_key: self.dimension_key,
            // The Sobol index is 32 bits: images beyond 2^32 samples wrap (and repeat points).
            pixel: (pixel << k) as u32,
            pixel_key: mix64(pixel ^ key) as u32,
            sample_mask: if k == 0 { 0 } else { !0u32 << (32 - k.min(32)) },
            pixel_hash: mix64(pixel.wrapping_mul(GOLDEN) ^ key),
        }
    }
}

/// The part of a pixel's samplers that does not depend on the sample number (the permuted Morton
/// index costs one hash per base-4 digit: paid once per pixel, not per sample).
#[derive(Clone, Copy, Debug)]
pub struct ZSobolPixel {
    /// Hashed with the dimension for its scramble seeds.
    dimension_key: u64,
    /// The permuted pixel part of the Sobol index, shifted above the sample bits.
    pixel: u32,
    /// Varies the sample-number permutation between pixels.
    pixel_key: u32,
    /// The sample number's bits once bit-reversed (the top log2(spp) bits).
    sample_mask: u32,
    /// Seeds the independent numbers beyond [`SOBOL_DIMENSIONS`].
    pixel_hash: u64,
}

impl ZSobolPixel {
    /// The sampler of sample `sample` of this pixel.
    #[inline]
    pub fn sampler(&self, sample: u32) -> ZSobolSampler {
        let sample_reversed = sample.reverse_bits() & self.sample_mask;
        ZSobolSampler {
            pixel: *self,
            sample_reversed,
            sample_hash: mix64(self.pixel_hash ^ (sample as u64).wrapping_mul(GOLDEN)),
            dimension: 0,
        }
    }
}

/// The sampler of one camera sample (see the module documentation).
#[derive(Clone, Debug)]
pub struct ZSobolSampler {
    pixel: ZSobolPixel,
    /// The sample number bit-reversed and masked to its log2(spp) bits (at the top).
    sample_reversed: u32,
    /// Seeds the independent numbers beyond [`SOBOL_DIMENSIONS`].
    sample_hash: u64,
    dimension: u32,
}

impl ZSobolSampler {
    /// One 64-bit random value of the dimension (below [`SOBOL_DIMENSIONS`]): the
    /// sample-permutation seed and two value scrambles.
    #[inline]
    fn dimension_hash(&self) -> u64 {
        DIMENSION_HASHES[self.dimension as usize] ^ self.pixel.dimension_key
    }

    /// The Sobol index of the current dimension: the pixel part and the sample number under a
    /// nested permutation drawn for (pixel, dimension).
    #[inline]
    fn index(&self, h: u64) -> u32 {
        // The sample number is kept bit-reversed, where the Laine–Karras permutation makes each
        // bit depend on the bits below it, i.e. on the more significant bits of the number: so
        // the samples sharing their higher bits stay together (nested), as a net needs. Only its
        // top log2(spp) bits are the sample's (the lower ones are the same for every sample).
        let p = laine_karras(
            self.sample_reversed,
            (h >> 32) as u32 ^ self.pixel.pixel_key,
        ) & self.pixel.sample_mask;
        self.pixel.pixel | p.reverse_bits()
    }

    /// 64 independent bits for dimension pairs beyond [`SOBOL_DIMENSIONS`].
    #[inline]
    fn hashed(&self) -> u64 {
        mix64(self.sample_hash ^ (self.dimension as u64).wrapping_mul(GOLDEN))
    }

    /// A number in [0, 1) as 32-bit fixed point.
    #[inline]
    pub fn next_uniform_u32(&mut self) -> u32 {
        let v = if self.dimension < SOBOL_DIMENSIONS {
            let h = self.dimension_hash();
            laine_karras(self.index(h), h as u32).reverse_bits()
        } else {
            self.hashed() as u32
        };
        self.dimension += 1;
        v
    }

    /// A number in [0, 1).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        to_f32(self.next_uniform_u32())
    }

    /// A point in [0, 1)².
    #[inline(always)]
    pub fn next_2d(&mut self) -> Vec2 {
        let (x, y) = if self.dimension < SOBOL_DIMENSIONS {
            let h = self.dimension_hash();
            let index = self.index(h);
            let s1 = (h.wrapping_mul(GOLDEN) >> 32) as u32;
            // Owen-scrambled Sobol dimensions 0 and 1: sobol_0(i) reversed is i itself.
            (
                laine_karras(index, h as u32).reverse_bits(),
                laine_karras(sobol_1_reversed(index), s1).reverse_bits(),
            )
        } else {
            let h = self.hashed();
            (h as u32, (h >> 32) as u32)
        };
        self.dimension += 2;
        Vec2::new(to_f32(x), to_f32(y))
    }

    /// Moves past `n` dimensions without working them out.
    #[inline]
    pub fn skip(&mut self, n: u32) {
        self.dimension += n;
    }

    /// 32 bits for uses that need an integer (stochastic choices made elsewhere): a hash of the
    /// sample and the dimension, not a Sobol value.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let h = self.hashed();
        self.dimension += 1;
        (h >> 32) as u32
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

    /// The scramble on reversed values is the same Owen scramble: the sampler's fast path
    /// (values kept bit-reversed, one reversal at the end) gives the points of the definition.
    #[test]
    fn reversed_domain_scramble_matches_the_definition() {
        let mut r = crate::sampler::Sampler::new(5, 0, 0);
        for _ in 0..5000 {
            let (i, seed) = (r.next_u32(), r.next_u32());
            assert_eq!(
                laine_karras(i, seed).reverse_bits(),
                owen_scramble(sobol_0(i), seed)
            );
            assert_eq!(
                laine_karras(sobol_1_reversed(i), seed).reverse_bits(),
                owen_scramble(sobol_1(i), seed)
            );
        }
    }

    /// Dimensions beyond [`SOBOL_DIMENSIONS`] are hashed numbers: uniform, and different per sample.
    #[test]
    fn hashed_dimensions_are_uniform_and_per_sample() {
        let layout = ZSobolLayout::new(3, 16, 16, 64);
        let mut sum = 0.0f64;
        let mut firsts = std::collections::HashSet::new();
        let n = 16 * 16 * 64;
        for i in 0..n {
            let mut z = layout.sampler(i % 16, (i / 16) % 16, i / 256);
            for _ in 0..SOBOL_DIMENSIONS / 2 {
                z.next_2d();
            }
            let p = z.next_2d();
            assert!((0.0..1.0).contains(&p.x) && (0.0..1.0).contains(&p.y));
            sum += (p.x + p.y) as f64;
            firsts.insert(p.x.to_bits());
        }
        let mean = sum / (2 * n) as f64;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
        assert!(
            firsts.len() > n as usize * 9 / 10,
            "{} distinct",
            firsts.len()
        );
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
