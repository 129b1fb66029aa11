//! One BTF slice (the sample under one light, seen from one view), stored compactly.
//!
//! 8-bit data stays 8-bit and 16-bit stays 16-bit; conversion to linear `f32` happens at fetch, through a
//! lookup table for 8-bit data (DESIGN.md §3: Bonn JPEGs decode as value/255 by default).

use crate::BtfError;
use glam::Vec3;
use std::sync::{Arc, OnceLock};

/// How stored integer channel values map to linear radiance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Encoding {
    /// value / max (Bonn default; 16-bit PNG and EXR are always linear).
    #[default]
    Linear,
    /// The sRGB transfer curve.
    Srgb,
    /// (value / max)^g.
    Gamma(f32),
}

impl Encoding {
    /// Decodes a normalised value in [0, 1] to linear.
    pub fn to_linear(self, v: f32) -> f32 {
        match self {
            Encoding::Linear => v,
            Encoding::Srgb => {
                if v <= 0.04045 {
                    v / 12.92
                } else {
                    ((v + 0.055) / 1.055).powf(2.4)
                }
            }
            Encoding::Gamma(g) => v.max(0.0).powf(g),
        }
    }

    /// Encodes a linear value in [0, 1] (the inverse of [`Self::to_linear`]); used by the virtual gonioreflectometer.
    pub fn from_linear(self, v: f32) -> f32 {
        let v = v.clamp(0.0, 1.0);
        match self {
            Encoding::Linear => v,
            Encoding::Srgb => {
                if v <= 0.0031308 {
                    v * 12.92
                } else {
                    1.055 * v.powf(1.0 / 2.4) - 0.055
                }
            }
            Encoding::Gamma(g) => v.powf(1.0 / g),
        }
    }

    /// The 256-entry table for 8-bit data (shared per encoding).
    pub fn lut8(self) -> Arc<[f32; 256]> {
        static LINEAR: OnceLock<Arc<[f32; 256]>> = OnceLock::new();
        static SRGB: OnceLock<Arc<[f32; 256]>> = OnceLock::new();
        let build = |e: Encoding| Arc::new(std::array::from_fn(|i| e.to_linear(i as f32 / 255.0)));
        match self {
            Encoding::Linear => LINEAR.get_or_init(|| build(Encoding::Linear)).clone(),
            Encoding::Srgb => SRGB.get_or_init(|| build(Encoding::Srgb)).clone(),
            Encoding::Gamma(_) => build(self),
        }
    }
}

impl std::fmt::Display for Encoding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Encoding::Linear => write!(f, "linear"),
            Encoding::Srgb => write!(f, "srgb"),
            Encoding::Gamma(g) => write!(f, "gamma({g})"),
        }
    }
}

impl std::str::FromStr for Encoding {
    type Err = BtfError;
    fn from_str(s: &str) -> Result<Self, BtfError> {
        let t = s.trim().to_ascii_lowercase();
        match t.as_str() {
            "linear" => return Ok(Encoding::Linear),
            "srgb" => return Ok(Encoding::Srgb),
            _ => {}
        }
        let g = t
            .strip_prefix("gamma")
            .map(|r| {
                r.trim()
                    .trim_start_matches(['(', ' ', '='])
                    .trim_end_matches(')')
                    .trim()
            })
            .and_then(|g| g.parse::<f32>().ok())
            .filter(|g| g.is_finite() && *g > 0.0);
        g.map(Encoding::Gamma)
            .ok_or_else(|| BtfError::BadEncoding(s.to_string()))
    }
}

impl serde::Serialize for Encoding {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> serde::Deserialize<'de> for Encoding {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// The stored sample type of a slice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum SampleKind {
    /// 8-bit per channel.
    U8,
    /// 16-bit per channel.
    U16,
    /// 32-bit float per channel.
    F32,
}

impl SampleKind {
    /// Bytes per channel value.
    pub fn bytes(self) -> usize {
        match self {
            SampleKind::U8 => 1,
            SampleKind::U16 => 2,
            SampleKind::F32 => 4,
        }
    }
}

impl std::fmt::Display for SampleKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SampleKind::U8 => "8-bit",
            SampleKind::U16 => "16-bit",
            SampleKind::F32 => "32-bit float",
        })
    }
}

/// RGB channel data, row-major, row 0 first.
#[derive(Debug, Clone)]
pub enum SliceData {
    /// 8-bit, converted through the slice's lookup table.
    U8(Vec<u8>),
    /// 16-bit, divided by 65535 then decoded by the encoding.
    U16(Vec<u16>),
    /// Linear floats.
    F32(Vec<f32>),
}

/// One decoded slice: width × height RGB texels.
#[derive(Debug, Clone)]
pub struct Slice {
    width: u32,
    height: u32,
    data: SliceData,
    encoding: Encoding,
    lut: Arc<[f32; 256]>,
}

impl Slice {
    /// A slice from RGB data (3 values per texel). Errors when the length does not match.
    pub fn new(
        width: u32,
        height: u32,
        data: SliceData,
        encoding: Encoding,
    ) -> Result<Slice, BtfError> {
        let n = width as usize * height as usize * 3;
        let len = match &data {
            SliceData::U8(v) => v.len(),
            SliceData::U16(v) => v.len(),
            SliceData::F32(v) => v.len(),
        };
        if len != n || width == 0 || height == 0 {
            return Err(BtfError::Options(format!(
                "slice data has {len} values, a {width}×{height} RGB slice needs {n}"
            )));
        }
        Ok(Slice {
            width,
            height,
            data,
            encoding,
            lut: encoding.lut8(),
        })
    }

    /// Width in texels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The stored data.
    pub fn data(&self) -> &SliceData {
        &self.data
    }

    /// The channel encoding.
    pub fn encoding(&self) -> Encoding {
        self.encoding
    }

    /// The stored sample type.
    pub fn kind(&self) -> SampleKind {
        match self.data {
            SliceData::U8(_) => SampleKind::U8,
            SliceData::U16(_) => SampleKind::U16,
            SliceData::F32(_) => SampleKind::F32,
        }
    }

    /// Bytes of decoded data (what the cache budget counts).
    pub fn bytes(&self) -> usize {
        self.width as usize * self.height as usize * 3 * self.kind().bytes()
    }

    /// Linear RGB of texel (x, y), which must be in range.
    #[inline(always)]
    pub fn texel(&self, x: u32, y: u32) -> [f32; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        self.texel_at(i)
    }

    /// Linear RGB at a flat channel index (3 × texel index).
    #[inline(always)]
    pub(crate) fn texel_at(&self, i: usize) -> [f32; 3] {
        match &self.data {
            SliceData::U8(v) => {
                let t = &v[i..i + 3];
                [
                    self.lut[t[0] as usize],
                    self.lut[t[1] as usize],
                    self.lut[t[2] as usize],
                ]
            }
            SliceData::U16(v) => {
                let t = &v[i..i + 3];
                let f = |x: u16| {
                    let l = x as f32 * (1.0 / 65535.0);
                    if self.encoding == Encoding::Linear {
                        l
                    } else {
                        self.encoding.to_linear(l)
                    }
                };
                [f(t[0]), f(t[1]), f(t[2])]
            }
            SliceData::F32(v) => [v[i], v[i + 1], v[i + 2]],
        }
    }

    /// Where the samples start, with the bytes per sample in the top byte: what
    /// [`prefetch_taps`] needs to request texels without reading this header.
    #[inline]
    pub(crate) fn prefetch_hint(&self) -> u64 {
        let (ptr, bytes) = match &self.data {
            SliceData::U8(v) => (v.as_ptr() as u64, 1u64),
            SliceData::U16(v) => (v.as_ptr() as u64, 2),
            SliceData::F32(v) => (v.as_ptr() as u64, 4),
        };
        (ptr & ((1 << 56) - 1)) | bytes << 56
    }

    /// Σ_j w[j] · texel at flat channel index idx[j]: the four bilinear taps, one dispatch on the storage.
    #[inline(always)]
    pub(crate) fn taps4(&self, idx: &[usize; 4], w: &[f32; 4]) -> [f32; 3] {
        let mut t = [0.0f32; 3];
        match &self.data {
            // Linear 8-bit (Bonn's default): the table is x/255, so weigh the bytes and scale once.
            SliceData::U8(v) if self.encoding == Encoding::Linear => {
                #[cfg(target_arch = "x86_64")]
                if idx[0].max(idx[1]).max(idx[2]).max(idx[3]) + 4 <= v.len() {
                    // SAFETY: each tap reads the 4 bytes at idx[j] ≤ len − 4.
                    return unsafe { taps4_linear_u8_sse2(v.as_ptr(), idx, w) };
                }
                t = taps4_linear_u8(v, idx, w);
            }
            SliceData::U8(v) => {
                let lut = &*self.lut;
                for j in 0..4 {
                    let p = &v[idx[j]..idx[j] + 3];
                    t[0] += w[j] * lut[p[0] as usize];
                    t[1] += w[j] * lut[p[1] as usize];
                    t[2] += w[j] * lut[p[2] as usize];
                }
            }
            _ => {
                for j in 0..4 {
                    let p = self.texel_at(idx[j]);
                    t[0] += w[j] * p[0];
                    t[1] += w[j] * p[1];
                    t[2] += w[j] * p[2];
                }
            }
        }
        t
    }

    /// Mean linear RGB over all texels.
    pub fn mean(&self) -> Vec3 {
        let n = self.width as usize * self.height as usize;
        let mut s = [0f64; 3];
        for i in 0..n {
            let t = self.texel_at(i * 3);
            for c in 0..3 {
                s[c] += t[c] as f64;
            }
        }
        Vec3::new(s[0] as f32, s[1] as f32, s[2] as f32) / n as f32
    }

    /// The same slice with another encoding (shares nothing; used for encoding overrides).
    pub fn with_encoding(mut self, e: Encoding) -> Slice {
        self.encoding = e;
        self.lut = e.lut8();
        self
    }
}

/// [`Slice::taps4`] of linear 8-bit data (Bonn's default): the table is x/255, so weigh the bytes
/// and scale once.
#[inline(always)]
fn taps4_linear_u8(v: &[u8], idx: &[usize; 4], w: &[f32; 4]) -> [f32; 3] {
    let mut t = [0.0f32; 3];
    for j in 0..4 {
        let p = &v[idx[j]..idx[j] + 3];
        t[0] += w[j] * p[0] as f32;
        t[1] += w[j] * p[1] as f32;
        t[2] += w[j] * p[2] as f32;
    }
    t.map(|c| c * (1.0 / 255.0))
}

/// [`taps4_linear_u8`] with SSE2 (part of every x86-64): one tap's RGB (and
/// the next byte, weighed and dropped) per vector, the same operations in the same order per
/// channel as the scalar loop, so the same bits.
///
/// # Safety
/// `p.add(idx[j] + 3)` must be in bounds of one allocation for every j.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn taps4_linear_u8_sse2(p: *const u8, idx: &[usize; 4], w: &[f32; 4]) -> [f32; 3] {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is in the x86-64 baseline; reads are in bounds by the caller's contract.
    unsafe {
        let zero = _mm_setzero_si128();
        let mut acc = _mm_setzero_ps();
        for j in 0..4 {
            let bytes = (p.add(idx[j]) as *const i32).read_unaligned();
            let v = _mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(bytes), zero), zero);
            acc = _mm_add_ps(acc, _mm_mul_ps(_mm_cvtepi32_ps(v), _mm_set1_ps(w[j])));
        }
        acc = _mm_mul_ps(acc, _mm_set1_ps(1.0 / 255.0));
        let mut out = [0.0f32; 4];
        _mm_storeu_ps(out.as_mut_ptr(), acc);
        [out[0], out[1], out[2]]
    }
}

/// Asks the memory system for the cache lines of four taps (flat channel indices) of the slice
/// whose [`Slice::prefetch_hint`] is `hint`. Only a hint: nothing is read, so a stale or zero
/// hint is harmless.
#[inline(always)]
pub(crate) fn prefetch_taps(hint: u64, idx: &[usize; 4]) {
    let base = (hint & ((1 << 56) - 1)) as usize;
    let bytes = (hint >> 56) as usize;
    let first = |i: usize| base.wrapping_add(i * bytes);
    let last = |i: usize| base.wrapping_add((i + 3) * bytes).wrapping_sub(1);
    // Taps (0, 1) and (2, 3) are row neighbours: one or two lines per row, requested once each.
    for r in [0, 2] {
        let (a, b) = (first(idx[r]), last(idx[r + 1]));
        prefetch_line(a);
        if b >> 6 != a >> 6 {
            prefetch_line(b);
        }
    }
}

/// Asks for the cache line holding `addr` (a hint: nothing is read).
#[inline(always)]
pub(crate) fn prefetch_line(addr: usize) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `_mm_prefetch` never faults and does not dereference in the language's sense.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(addr as *const i8)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = addr;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_arch = "x86_64")]
    proptest::proptest! {
        /// The SSE2 taps give the scalar taps' bits, for random bytes, taps and weights.
        #[test]
        fn sse2_taps_equal_scalar_taps(
            data in proptest::collection::vec(proptest::prelude::any::<u8>(), 64..300),
            pick in proptest::array::uniform4(0.0f64..1.0),
            w in proptest::array::uniform4(-2.0f32..2.0),
        ) {
            let texels = (data.len() - 1) / 3;
            let idx = pick.map(|p| ((p * texels as f64) as usize).min(texels - 1) * 3);
            let scalar = taps4_linear_u8(&data, &idx, &w);
            // SAFETY: idx[j] + 3 ≤ 3·texels ≤ len − 1, so 4 bytes from each tap are in bounds.
            let simd = unsafe { taps4_linear_u8_sse2(data.as_ptr(), &idx, &w) };
            proptest::prop_assert_eq!(scalar.map(f32::to_bits), simd.map(f32::to_bits));
        }
    }

    #[test]
    fn encodings_parse_and_round_trip() {
        assert_eq!("linear".parse::<Encoding>().unwrap(), Encoding::Linear);
        assert_eq!("sRGB".parse::<Encoding>().unwrap(), Encoding::Srgb);
        assert_eq!(
            "gamma(2.2)".parse::<Encoding>().unwrap(),
            Encoding::Gamma(2.2)
        );
        assert_eq!(
            "gamma 1.8".parse::<Encoding>().unwrap(),
            Encoding::Gamma(1.8)
        );
        assert!("gamma(-1)".parse::<Encoding>().is_err());
        assert!("log".parse::<Encoding>().is_err());
        for e in [Encoding::Linear, Encoding::Srgb, Encoding::Gamma(2.2)] {
            assert_eq!(e.to_string().parse::<Encoding>().unwrap(), e);
            for v in [0.0, 0.01, 0.3, 0.9, 1.0] {
                assert!((e.to_linear(e.from_linear(v)) - v).abs() < 1e-5);
            }
        }
        // sRGB 60/255 is 0.0452 linear, not 0.235.
        assert!((Encoding::Srgb.lut8()[60] - 0.045186).abs() < 1e-4);
    }

    #[test]
    fn compact_storage_and_fetch() {
        let s = Slice::new(
            2,
            1,
            SliceData::U8(vec![0, 51, 255, 10, 20, 30]),
            Encoding::Linear,
        )
        .unwrap();
        assert_eq!(s.bytes(), 6);
        assert_eq!(s.texel(0, 0), [0.0, 0.2, 1.0]);
        let t = Slice::new(
            1,
            1,
            SliceData::U16(vec![0, 65535, 32768]),
            Encoding::Linear,
        )
        .unwrap();
        assert_eq!(t.bytes(), 6);
        assert_eq!(t.texel(0, 0)[1], 1.0);
        assert!(Slice::new(2, 2, SliceData::U8(vec![0; 3]), Encoding::Linear).is_err());
    }
}
