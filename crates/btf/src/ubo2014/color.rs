//! Colour models of Bonn DFMF files (btflib `undecorrelate.m`) and their inverse decoding to RGB.

/// The ε of Bonn's logarithmic models and of the dynamic-range reduction: values are stored as
/// log(v + ε), decoded as exp(·) − ε.
pub const DRR_EPS: f32 = 1e-5;

/// YUV → RGB (btflib's `mat_YUV2RGB`), row-major.
const YUV2RGB: [[f32; 3]; 3] = [
    [1.0, 0.0, 1.13983],
    [1.0, -0.39465, -0.5806],
    [1.0, 2.03211, 0.0],
];
/// YCoCg → RGB (btflib's `mat_YCoCg2RGB`), row-major.
const YCOCG2RGB: [[f32; 3]; 3] = [[1.0, 1.0, -1.0], [1.0, 0.0, 1.0], [1.0, -1.0, -1.0]];

/// How the three decoded channels of a factored file relate to linear RGB.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ColorModel {
    /// 0: the channels are RGB.
    Rgb,
    /// 1: YUV.
    Yuv,
    /// 3: a per-file PCA basis: RGB = c·M + mean (c a row vector).
    Pca {
        /// The file's 3×3 colour transformation matrix, row-major.
        matrix: [[f32; 3]; 3],
        /// The file's colour mean.
        mean: [f32; 3],
    },
    /// 4: YCoCg.
    YCoCg,
    /// 9: log Y, linear U and V.
    YlogUv,
    /// 10: log Y, sign-preserving log U and V.
    YlogUlogVlog,
    /// 11: log Y, U and V divided by Y.
    YlogUdivYVdivY,
    /// 12: log RGB (also FMF files with dynamic-range reduction).
    LogRgb,
}

impl ColorModel {
    /// The model of a DFMF `color_model` code, or `None` for a code btf-trace does not decode.
    pub fn from_code(code: i32, matrix: [[f32; 3]; 3], mean: [f32; 3]) -> Option<ColorModel> {
        Some(match code {
            0 => ColorModel::Rgb,
            1 => ColorModel::Yuv,
            3 => ColorModel::Pca { matrix, mean },
            4 => ColorModel::YCoCg,
            9 => ColorModel::YlogUv,
            10 => ColorModel::YlogUlogVlog,
            11 => ColorModel::YlogUdivYVdivY,
            12 => ColorModel::LogRgb,
            _ => return None,
        })
    }

    /// The file's code for this model.
    pub fn code(&self) -> i32 {
        match self {
            ColorModel::Rgb => 0,
            ColorModel::Yuv => 1,
            ColorModel::Pca { .. } => 3,
            ColorModel::YCoCg => 4,
            ColorModel::YlogUv => 9,
            ColorModel::YlogUlogVlog => 10,
            ColorModel::YlogUdivYVdivY => 11,
            ColorModel::LogRgb => 12,
        }
    }

    /// A short name, as `info` prints it.
    pub fn name(&self) -> &'static str {
        match self {
            ColorModel::Rgb => "RGB",
            ColorModel::Yuv => "YUV",
            ColorModel::Pca { .. } => "PCA",
            ColorModel::YCoCg => "YCoCg",
            ColorModel::YlogUv => "Ylog_UV",
            ColorModel::YlogUlogVlog => "Ylog_Ulog_Vlog",
            ColorModel::YlogUdivYVdivY => "Ylog_UdivY_VdivY",
            ColorModel::LogRgb => "log RGB",
        }
    }

    /// Whether RGB is a linear function of the channels (plus a constant), so that blending the
    /// factors before the dot product gives the blend of the decoded values.
    pub fn is_linear(&self) -> bool {
        matches!(
            self,
            ColorModel::Rgb | ColorModel::Yuv | ColorModel::Pca { .. } | ColorModel::YCoCg
        )
    }

    /// The linear part of a linear model: RGB = L·c (+ `offset` · Σ weights).
    #[inline]
    pub(crate) fn linear(&self, c: [f32; 3]) -> [f32; 3] {
        match self {
            ColorModel::Yuv => mat(&YUV2RGB, c),
            ColorModel::YCoCg => mat(&YCOCG2RGB, c),
            ColorModel::Pca { matrix, .. } => [
                c[0] * matrix[0][0] + c[1] * matrix[1][0] + c[2] * matrix[2][0],
                c[0] * matrix[0][1] + c[1] * matrix[1][1] + c[2] * matrix[2][1],
                c[0] * matrix[0][2] + c[1] * matrix[1][2] + c[2] * matrix[2][2],
            ],
            _ => c,
        }
    }

    /// The constant of a linear model (the PCA mean), added once per unit of weight.
    #[inline]
    pub(crate) fn offset(&self) -> [f32; 3] {
        match self {
            ColorModel::Pca { mean, .. } => *mean,
            _ => [0.0; 3],
        }
    }

    /// Linear RGB of one decoded texel's channels (any model).
    #[inline]
    pub fn decode(&self, c: [f32; 3]) -> [f32; 3] {
        let e = DRR_EPS;
        match self {
            ColorModel::Rgb | ColorModel::Yuv | ColorModel::Pca { .. } | ColorModel::YCoCg => {
                let l = self.linear(c);
                let o = self.offset();
                [l[0] + o[0], l[1] + o[1], l[2] + o[2]]
            }
            ColorModel::YlogUv => mat(&YUV2RGB, [c[0].exp() - e, c[1], c[2]]),
            ColorModel::YlogUlogVlog => {
                // sign(v)·exp(|v| + log ε), with MATLAB's sign(0) = 0.
                let signed_log = |v: f32| {
                    if v == 0.0 {
                        0.0
                    } else {
                        v.signum() * (v.abs().exp() * e)
                    }
                };
                mat(
                    &YUV2RGB,
                    [c[0].exp() - e, signed_log(c[1]), signed_log(c[2])],
                )
            }
            ColorModel::YlogUdivYVdivY => {
                let y = c[0].exp() - e;
                mat(&YUV2RGB, [y, c[1] * (y + e), c[2] * (y + e)])
            }
            ColorModel::LogRgb => c.map(|v| v.exp() - e),
        }
    }
}

#[inline]
fn mat(m: &[[f32; 3]; 3], c: [f32; 3]) -> [f32; 3] {
    [
        m[0][0] * c[0] + m[0][1] * c[1] + m[0][2] * c[2],
        m[1][0] * c[0] + m[1][1] * c[1] + m[1][2] * c[2],
        m[2][0] * c[0] + m[2][1] * c[1] + m[2][2] * c[2],
    ]
}
