//! Colour models of Bonn's DFMF files (btflib `undecorrelate.m`): how the three stored channels map
//! back to linear RGB. The writer applies the forward transform before factorising each channel.

use crate::BtfError;

/// The offset that keeps logarithms finite at zero radiance (btflib's default `drr_eps`).
pub const LOG_EPS: f32 = 1e-5;

/// btflib's YUV → RGB matrix (row-major: RGB = M · YUV).
pub const YUV_TO_RGB: [[f32; 3]; 3] = [
    [1.0, 0.0, 1.13983],
    [1.0, -0.39465, -0.5806],
    [1.0, 2.03211, 0.0],
];

/// A colour model the writer can store (the id is the file's `color_model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorModel {
    /// Model 0: the channels are R, G, B.
    #[default]
    Rgb,
    /// Model 1: Y, U, V (linear), RGB = [`YUV_TO_RGB`] · YUV.
    Yuv,
    /// Model 11 (`Ylog_UdivY_VdivY`): ln(Y + ε), U / (Y + ε), V / (Y + ε), ε = [`LOG_EPS`]. The
    /// logarithm evens out highlights and shadows; chroma divided by luminance stays bounded.
    Ylog,
}

impl ColorModel {
    /// The file's `color_model` id.
    pub fn id(self) -> i32 {
        match self {
            ColorModel::Rgb => 0,
            ColorModel::Yuv => 1,
            ColorModel::Ylog => 11,
        }
    }

    /// Whether stored values are linear in RGB (a blend of stored values decodes to the blend of RGB).
    pub fn is_linear(self) -> bool {
        !matches!(self, ColorModel::Ylog)
    }

    /// Linear RGB → stored channels. Negative RGB is clamped to 0 for the logarithmic model, whose
    /// luminance must stay above −ε.
    #[inline]
    pub fn forward(self, rgb: [f32; 3]) -> [f32; 3] {
        match self {
            ColorModel::Rgb => rgb,
            ColorModel::Yuv => mul(&rgb_to_yuv(), rgb),
            ColorModel::Ylog => {
                let [y, u, v] = mul(&rgb_to_yuv(), rgb.map(|c| c.max(0.0)));
                // Y of non-negative RGB is ≥ 0 up to rounding; keep the log argument ≥ ε.
                let d = y.max(0.0) + LOG_EPS;
                [d.ln(), u / d, v / d]
            }
        }
    }

    /// Stored channels → linear RGB, exactly as btflib's `undecorrelate` does.
    #[inline]
    pub fn inverse(self, c: [f32; 3]) -> [f32; 3] {
        match self {
            ColorModel::Rgb => c,
            ColorModel::Yuv => mul(&YUV_TO_RGB, c),
            ColorModel::Ylog => {
                let y = c[0].exp() - LOG_EPS;
                mul(&YUV_TO_RGB, [y, c[1] * (y + LOG_EPS), c[2] * (y + LOG_EPS)])
            }
        }
    }

    /// The channel names written into the file's meta data: the decoded channels, R, G, B.
    pub fn channel_names(self) -> [&'static str; 3] {
        ["R", "G", "B"]
    }
}

impl std::fmt::Display for ColorModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ColorModel::Rgb => "rgb (model 0)",
            ColorModel::Yuv => "yuv (model 1)",
            ColorModel::Ylog => "ylog (model 11, Ylog_UdivY_VdivY)",
        })
    }
}

impl std::str::FromStr for ColorModel {
    type Err = BtfError;
    fn from_str(s: &str) -> Result<Self, BtfError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "rgb" | "0" => Ok(ColorModel::Rgb),
            "yuv" | "1" => Ok(ColorModel::Yuv),
            "ylog" | "11" => Ok(ColorModel::Ylog),
            _ => Err(BtfError::Options(format!(
                "unknown colour model `{s}`; use rgb, yuv or ylog"
            ))),
        }
    }
}

#[inline]
fn mul(m: &[[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// The exact inverse of [`YUV_TO_RGB`] (computed in f64 once), so that rgb → yuv → rgb is the identity
/// up to f32 rounding whatever the rounding of the published forward coefficients.
fn rgb_to_yuv() -> [[f32; 3]; 3] {
    static M: std::sync::OnceLock<[[f32; 3]; 3]> = std::sync::OnceLock::new();
    *M.get_or_init(|| {
        let a = YUV_TO_RGB.map(|r| r.map(f64::from));
        let cof = |r: usize, c: usize| {
            let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
            let (c1, c2) = ((c + 1) % 3, (c + 2) % 3);
            a[r1][c1] * a[r2][c2] - a[r1][c2] * a[r2][c1]
        };
        let det: f64 = (0..3).map(|c| a[0][c] * cof(0, c)).sum();
        // inverse = adjugate / det; adjugate[r][c] = cofactor[c][r].
        std::array::from_fn(|r| std::array::from_fn(|c| (cof(c, r) / det) as f32))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn forward_yuv_is_the_usual_bt601_luma() {
        let m = rgb_to_yuv();
        for (got, want) in m[0].iter().zip([0.299, 0.587, 0.114]) {
            assert!((got - want).abs() < 1e-3, "{m:?}");
        }
    }

    proptest! {
        #[test]
        fn every_model_round_trips(r in 0.0f32..4.0, g in 0.0f32..4.0, b in 0.0f32..4.0) {
            for m in [ColorModel::Rgb, ColorModel::Yuv, ColorModel::Ylog] {
                let back = m.inverse(m.forward([r, g, b]));
                for (x, y) in back.iter().zip([r, g, b]) {
                    prop_assert!((x - y).abs() <= 1e-5 + 1e-5 * y, "{m}: {back:?} vs {:?}", [r, g, b]);
                }
            }
        }
    }
}
