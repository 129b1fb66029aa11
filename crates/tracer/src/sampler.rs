//! Deterministic per-sample random numbers.
//!
//! Each camera sample owns its numbers, a function of (seed, full-image pixel, sample index)
//! only, so they never depend on which thread renders it, in what order, or which crop of the
//! image is rendered: `--threads 1` and `--threads 2` give bit-identical images. Two kinds
//! ([`SamplerKind`]): independent PCG32 streams ([`Sampler`]), and Owen-scrambled Sobol points in
//! Morton order ([`crate::sobol::ZSobolSampler`], the default), which stratify each pixel's samples
//! in every dimension and lower the error at equal samples.

use crate::sobol::{ZSobolLayout, ZSobolPixel, ZSobolSampler};
use glam::Vec2;

/// Which sampler a render uses (`--sampler`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SamplerKind {
    /// Independent uniform random numbers (PCG32 per sample).
    Independent,
    /// Owen-scrambled Sobol in Morton order over the image (pbrt-v4's ZSobol idea).
    #[default]
    ZSobol,
}

/// What the samplers of one render share (built once per render).
#[derive(Clone, Copy, Debug)]
pub enum SamplerSetup {
    /// Independent streams from the seed.
    Independent(u64),
    /// The Sobol index layout of the full image.
    ZSobol(ZSobolLayout),
}

impl SamplerSetup {
    /// The set-up of a `width × height` (full) image at `spp` samples per pixel.
    pub fn new(kind: SamplerKind, seed: u64, width: u32, height: u32, spp: u32) -> SamplerSetup {
        match kind {
            SamplerKind::Independent => SamplerSetup::Independent(seed),
            SamplerKind::ZSobol => {
                SamplerSetup::ZSobol(ZSobolLayout::new(seed, width, height, spp))
            }
        }
    }

    /// The sampler of sample `sample` of full-image pixel (`x`, `y`) of an image `width` wide.
    pub fn sampler(&self, x: u32, y: u32, width: u32, sample: u32) -> PixelSampler {
        self.pixel(x, y, width).sampler(sample)
    }

    /// The samplers of full-image pixel (`x`, `y`) of an image `width` wide: what they share is
    /// worked out once, so a renderer asks for this per pixel and then per sample.
    pub fn pixel(&self, x: u32, y: u32, width: u32) -> PixelSetup {
        match self {
            SamplerSetup::Independent(seed) => PixelSetup::Independent {
                seed: *seed,
                pixel: y as u64 * width as u64 + x as u64,
            },
            SamplerSetup::ZSobol(l) => PixelSetup::ZSobol(l.pixel(x, y)),
        }
    }
}

/// The samplers of one pixel ([`SamplerSetup::pixel`]).
#[derive(Clone, Copy, Debug)]
pub enum PixelSetup {
    /// Independent streams of one pixel (row-major index in the full image).
    Independent {
        /// The render seed.
        seed: u64,
        /// Row-major pixel index in the full image.
        pixel: u64,
    },
    /// The pixel's part of the Sobol index.
    ZSobol(ZSobolPixel),
}

impl PixelSetup {
    /// The sampler of sample `sample` of this pixel.
    #[inline]
    pub fn sampler(&self, sample: u32) -> PixelSampler {
        match self {
            PixelSetup::Independent { seed, pixel } => {
                PixelSampler::Independent(Sampler::new(*seed, *pixel, sample as u64))
            }
            PixelSetup::ZSobol(p) => PixelSampler::ZSobol(p.sampler(sample)),
        }
    }
}

/// The numbers of one camera sample: the integrator's source of randomness.
#[derive(Clone, Debug)]
pub enum PixelSampler {
    /// Independent numbers.
    Independent(Sampler),
    /// Low-discrepancy numbers, one dimension per call.
    ZSobol(ZSobolSampler),
}

impl PixelSampler {
    /// 32 bits (for stochastic choices that take an integer seed).
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        match self {
            PixelSampler::Independent(s) => s.next_u32(),
            PixelSampler::ZSobol(s) => s.next_u32(),
        }
    }

    /// A number in [0, 1) as 32-bit fixed point (one dimension, at full precision).
    #[inline]
    pub fn next_uniform_u32(&mut self) -> u32 {
        match self {
            PixelSampler::Independent(s) => s.next_u32(),
            PixelSampler::ZSobol(s) => s.next_uniform_u32(),
        }
    }

    /// A number in [0, 1).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        match self {
            PixelSampler::Independent(s) => s.next_f32(),
            PixelSampler::ZSobol(s) => s.next_f32(),
        }
    }

    /// A point in [0, 1)².
    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        match self {
            PixelSampler::Independent(s) => s.next_2d(),
            PixelSampler::ZSobol(s) => s.next_2d(),
        }
    }

    /// Moves past the point [`PixelSampler::next_2d`] would return without working it out: the
    /// numbers drawn afterwards are the same as after a `next_2d` (for a draw the caller turns
    /// out not to need, keeping the dimensions of all paths aligned).
    #[inline]
    pub fn skip_2d(&mut self) {
        match self {
            PixelSampler::Independent(s) => s.skip(2),
            PixelSampler::ZSobol(s) => s.skip(2),
        }
    }
}

pub(crate) use roller::hash::mix64;

/// A PCG32 (XSH-RR) generator seeded from (seed, pixel, sample).
#[derive(Clone, Debug)]
pub struct Sampler {
    state: u64,
    inc: u64,
}

const PCG_MULT: u64 = 6_364_136_223_846_793_005;

impl Sampler {
    /// The stream of sample `sample` of pixel `pixel` (row-major index) for a render seed.
    pub fn new(seed: u64, pixel: u64, sample: u64) -> Self {
        let a = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
        let b = mix64(a ^ pixel.wrapping_mul(0xd1b5_4a32_d192_ed03));
        let c = mix64(b ^ sample.wrapping_mul(0x8cb9_2ba7_2f3d_8dd7));
        let mut s = Sampler {
            state: 0,
            inc: (mix64(c ^ 0x2545_f491_4f6c_dd1d) << 1) | 1,
        };
        s.state = s.state.wrapping_mul(PCG_MULT).wrapping_add(s.inc);
        s.state = s.state.wrapping_add(c);
        s.state = s.state.wrapping_mul(PCG_MULT).wrapping_add(s.inc);
        s
    }

    /// The next 32 uniformly distributed bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Moves the stream past `n` numbers without producing them (the state steps as `n` calls
    /// of [`Sampler::next_u32`] would step it).
    #[inline]
    pub fn skip(&mut self, n: u32) {
        for _ in 0..n {
            self.state = self.state.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
        }
    }

    /// A uniform number in [0, 1) (24 bits, so 1.0 is never returned).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Two uniform numbers in [0, 1)².
    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        let x = self.next_f32();
        Vec2::new(x, self.next_f32())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_inputs_same_stream_and_distinct_pixels_differ() {
        let mut a = Sampler::new(7, 123, 4);
        let mut b = Sampler::new(7, 123, 4);
        let mut c = Sampler::new(7, 124, 4);
        let mut d = Sampler::new(8, 123, 4);
        let va: Vec<u32> = (0..16).map(|_| a.next_u32()).collect();
        let vb: Vec<u32> = (0..16).map(|_| b.next_u32()).collect();
        let vc: Vec<u32> = (0..16).map(|_| c.next_u32()).collect();
        let vd: Vec<u32> = (0..16).map(|_| d.next_u32()).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
        assert_ne!(va, vd);
    }

    #[test]
    fn skipping_equals_drawing() {
        for kind in [SamplerKind::Independent, SamplerKind::ZSobol] {
            let setup = SamplerSetup::new(kind, 3, 64, 64, 16);
            for (dims_before, pix) in [(0u32, 5u32), (3, 17), (30, 40), (31, 2), (40, 63)] {
                let mut a = setup.sampler(pix, pix / 2, 64, pix % 16);
                let mut b = a.clone();
                for _ in 0..dims_before {
                    a.next_f32();
                    b.next_f32();
                }
                a.next_2d();
                b.skip_2d();
                for _ in 0..8 {
                    assert_eq!(a.next_2d(), b.next_2d(), "{kind:?} after {dims_before}");
                    assert_eq!(a.next_uniform_u32(), b.next_uniform_u32());
                }
            }
        }
    }

    #[test]
    fn uniform_mean_and_range() {
        let mut s = Sampler::new(1, 2, 3);
        let n = 200_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let x = s.next_f32();
            assert!((0.0..1.0).contains(&x));
            sum += x as f64;
        }
        let mean = sum / n as f64;
        // Standard error is 1/sqrt(12 n) ≈ 6.5e-4.
        assert!((mean - 0.5).abs() < 4e-3, "mean {mean}");
    }
}
