//! Texture images, samplers (wrap modes, bilinear filtering), KHR_texture_transform, and the
//! sRGB transfer function.
//!
//! glTF texture coordinates put (0, 0) at the image's top-left texel; texel (i, j) has its centre
//! at ((i + 0.5)/W, (j + 0.5)/H).

use glam::{Vec2, Vec3, Vec4};
use std::sync::OnceLock;

/// Decoded texels, four channels each (missing channels filled: grey → RGB, alpha → 1).
#[derive(Clone, Debug)]
pub enum Texels {
    /// 8-bit channels, stored as the file encodes them (sRGB decoding happens at fetch).
    Rgba8(Vec<[u8; 4]>),
    /// Float channels (16-bit and float sources).
    RgbaF32(Vec<[f32; 4]>),
}

/// A texture image.
#[derive(Clone, Debug)]
pub struct Image {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Row-major texels, row 0 at the top.
    pub texels: Texels,
}

fn srgb_lut() -> &'static [f32; 256] {
    static LUT: OnceLock<[f32; 256]> = OnceLock::new();
    LUT.get_or_init(|| {
        let mut t = [0.0; 256];
        for (i, v) in t.iter_mut().enumerate() {
            *v = srgb_to_linear(i as f32 / 255.0);
        }
        t
    })
}

/// The sRGB electro-optical transfer function (IEC 61966-2-1).
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The inverse of [`srgb_to_linear`].
#[inline]
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

impl Image {
    /// A single-texel image (handy for constant textures in tests).
    pub fn constant(rgba: [f32; 4]) -> Image {
        Image {
            width: 1,
            height: 1,
            texels: Texels::RgbaF32(vec![rgba]),
        }
    }

    /// The texel at integer coordinates (already wrapped), decoded to linear when `srgb`.
    #[inline]
    pub fn texel(&self, x: u32, y: u32, srgb: bool) -> Vec4 {
        let i = (y as usize) * (self.width as usize) + x as usize;
        match &self.texels {
            Texels::Rgba8(t) => {
                let p = t[i];
                if srgb {
                    let lut = srgb_lut();
                    Vec4::new(
                        lut[p[0] as usize],
                        lut[p[1] as usize],
                        lut[p[2] as usize],
                        p[3] as f32 / 255.0,
                    )
                } else {
                    Vec4::new(p[0] as f32, p[1] as f32, p[2] as f32, p[3] as f32) / 255.0
                }
            }
            Texels::RgbaF32(t) => {
                let p = Vec4::from_array(t[i]);
                if srgb {
                    Vec4::new(
                        srgb_to_linear(p.x),
                        srgb_to_linear(p.y),
                        srgb_to_linear(p.z),
                        p.w,
                    )
                } else {
                    p
                }
            }
        }
    }

    /// Mean RGB over all texels (linear when `srgb`).
    pub fn mean_rgb(&self, srgb: bool) -> Vec3 {
        let n = (self.width as usize * self.height as usize).max(1);
        let mut acc = glam::DVec3::ZERO;
        for y in 0..self.height {
            for x in 0..self.width {
                acc += self.texel(x, y, srgb).truncate().as_dvec3();
            }
        }
        (acc / n as f64).as_vec3()
    }
}

/// glTF sampler wrap modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    /// Repeat (glTF default).
    Repeat,
    /// Mirror every other repetition.
    MirroredRepeat,
    /// Clamp to the edge texel.
    ClampToEdge,
}

impl Wrap {
    #[inline]
    fn apply(self, i: i64, n: u32) -> u32 {
        let n = n as i64;
        match self {
            Wrap::Repeat => i.rem_euclid(n) as u32,
            Wrap::ClampToEdge => i.clamp(0, n - 1) as u32,
            Wrap::MirroredRepeat => {
                let m = i.rem_euclid(2 * n);
                (if m < n { m } else { 2 * n - 1 - m }) as u32
            }
        }
    }
}

/// KHR_texture_transform: uv' = T·R·S·uv.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureTransform {
    /// Offset.
    pub offset: Vec2,
    /// Rotation in radians (counter-clockwise in UV space as the extension defines it).
    pub rotation: f32,
    /// Scale.
    pub scale: Vec2,
}

impl TextureTransform {
    /// Applies the transform to a UV.
    #[inline]
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let (s, c) = self.rotation.sin_cos();
        let p = uv * self.scale;
        // The extension's matrix: [c, s; −s, c] applied to (u, v) (its rotation turns
        // toward −v because v points down the image).
        Vec2::new(c * p.x + s * p.y, -s * p.x + c * p.y) + self.offset
    }

    /// The linear part's effect on a UV difference (for dP/du and dP/dv under a transform).
    #[inline]
    pub fn apply_vector(&self, d: Vec2) -> Vec2 {
        self.apply(d) - self.offset
    }
}

/// A material's use of a texture: which image, how it wraps, which UV set, which transform, and
/// whether its colour channels are sRGB-encoded (base colour, emissive) or linear data.
#[derive(Clone, Copy, Debug)]
pub struct TextureRef {
    /// Index into [`crate::scene::Scene::images`].
    pub image: u32,
    /// Wrap along u, v.
    pub wrap: [Wrap; 2],
    /// TEXCOORD set (0 or 1).
    pub tex_coord: u32,
    /// KHR_texture_transform, when present.
    pub transform: Option<TextureTransform>,
    /// Decode the colour channels from sRGB.
    pub srgb: bool,
    /// Bilinear (true) or nearest (false) magnification.
    pub bilinear: bool,
}

impl TextureRef {
    /// Looks the texture up at the interaction's UV sets.
    #[inline]
    pub fn sample(&self, images: &[Image], uvs: &[Vec2; 2]) -> Vec4 {
        let uv = uvs[(self.tex_coord as usize).min(1)];
        let uv = match &self.transform {
            Some(t) => t.apply(uv),
            None => uv,
        };
        match images.get(self.image as usize) {
            Some(img) => sample_image(img, uv, self.wrap, self.srgb, self.bilinear),
            None => Vec4::ONE,
        }
    }
}

/// Bilinear (or nearest) lookup of `img` at `uv`.
pub fn sample_image(img: &Image, uv: Vec2, wrap: [Wrap; 2], srgb: bool, bilinear: bool) -> Vec4 {
    if !(uv.x.is_finite() && uv.y.is_finite()) {
        return img.texel(0, 0, srgb);
    }
    let x = uv.x as f64 * img.width as f64 - 0.5;
    let y = uv.y as f64 * img.height as f64 - 0.5;
    if !bilinear {
        let xi = wrap[0].apply((x + 0.5).floor() as i64, img.width);
        let yi = wrap[1].apply((y + 0.5).floor() as i64, img.height);
        return img.texel(xi, yi, srgb);
    }
    let x0 = x.floor();
    let y0 = y.floor();
    let fx = (x - x0) as f32;
    let fy = (y - y0) as f32;
    let (x0, y0) = (x0 as i64, y0 as i64);
    let xa = wrap[0].apply(x0, img.width);
    let xb = wrap[0].apply(x0 + 1, img.width);
    let ya = wrap[1].apply(y0, img.height);
    let yb = wrap[1].apply(y0 + 1, img.height);
    let top = img.texel(xa, ya, srgb).lerp(img.texel(xb, ya, srgb), fx);
    let bottom = img.texel(xa, yb, srgb).lerp(img.texel(xb, yb, srgb), fx);
    top.lerp(bottom, fy)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker() -> Image {
        // 2×2: top-left red, top-right green, bottom-left blue, bottom-right white.
        Image {
            width: 2,
            height: 2,
            texels: Texels::Rgba8(vec![
                [255, 0, 0, 255],
                [0, 255, 0, 255],
                [0, 0, 255, 255],
                [255, 255, 255, 255],
            ]),
        }
    }

    #[test]
    fn uv_origin_is_top_left_and_centres_are_exact() {
        let img = checker();
        let w = [Wrap::Repeat; 2];
        assert_eq!(
            sample_image(&img, Vec2::new(0.25, 0.25), w, false, true),
            Vec4::new(1.0, 0.0, 0.0, 1.0)
        );
        assert_eq!(
            sample_image(&img, Vec2::new(0.75, 0.25), w, false, true),
            Vec4::new(0.0, 1.0, 0.0, 1.0)
        );
        assert_eq!(
            sample_image(&img, Vec2::new(0.25, 0.75), w, false, true),
            Vec4::new(0.0, 0.0, 1.0, 1.0)
        );
        // Halfway between the two top texels.
        let mid = sample_image(&img, Vec2::new(0.5, 0.25), w, false, true);
        assert!((mid - Vec4::new(0.5, 0.5, 0.0, 1.0)).length() < 1e-6);
    }

    #[test]
    fn wrap_modes() {
        assert_eq!(Wrap::Repeat.apply(-1, 4), 3);
        assert_eq!(Wrap::Repeat.apply(5, 4), 1);
        assert_eq!(Wrap::ClampToEdge.apply(-3, 4), 0);
        assert_eq!(Wrap::ClampToEdge.apply(9, 4), 3);
        assert_eq!(Wrap::MirroredRepeat.apply(4, 4), 3);
        assert_eq!(Wrap::MirroredRepeat.apply(-1, 4), 0);
        assert_eq!(Wrap::MirroredRepeat.apply(7, 4), 0);
        assert_eq!(Wrap::MirroredRepeat.apply(8, 4), 0);
    }

    #[test]
    fn srgb_round_trip_and_known_value() {
        for i in 0..=20 {
            let c = i as f32 / 20.0;
            assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-5);
        }
        // 0.5 sRGB ≈ 0.214 linear.
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
    }

    #[test]
    fn texture_transform_matches_extension_example() {
        // The extension's README: rotation by π/2 maps (1, 0) to (0, −1) before the offset.
        let t = TextureTransform {
            offset: Vec2::new(0.5, 0.0),
            rotation: std::f32::consts::FRAC_PI_2,
            scale: Vec2::ONE,
        };
        let p = t.apply(Vec2::new(1.0, 0.0));
        assert!((p - Vec2::new(0.5, -1.0)).length() < 1e-6, "{p}");
        let s = TextureTransform {
            offset: Vec2::ZERO,
            rotation: 0.0,
            scale: Vec2::new(2.0, 3.0),
        };
        assert_eq!(s.apply(Vec2::new(0.5, 0.5)), Vec2::new(1.0, 1.5));
    }
}
