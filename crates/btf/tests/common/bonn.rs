//! Bonn `.btf` files built byte by byte from a description (independent of the crate's reader
//! and of any writer), with a closed-form decode of what they hold (f64, from btflib's formulas).
#![allow(dead_code)]

/// What to put in a file.
#[derive(Clone, Debug)]
pub struct Spec {
    /// The signature, e.g. `!DFMF08FCR`.
    pub sig: &'static str,
    pub meta_version: u32,
    pub cosine_flag: bool,
    pub xml: &'static str,
    /// (θ, φ) radians.
    pub lights: Vec<(f32, f32)>,
    pub views: Vec<(f32, f32)>,
    pub width: u32,
    pub height: u32,
    /// Rotation matrices (only written for signatures ending in R).
    pub rotations: u32,
    /// 2, 4 or 8.
    pub scalar: u8,
    /// U holds the texel rows (S·Vᵀ the angular ones).
    pub swapped: bool,
    /// DFMF colour model code.
    pub model: i32,
    /// Components per channel (FMF uses k[0]).
    pub k: [usize; 3],
    /// FMF extended header version (0–2) and its fields.
    pub fmf_version: u8,
    pub drr: u32,
    pub height_map: (u32, u32),
    pub pca_matrix: [[f32; 3]; 3],
    pub pca_mean: [f32; 3],
    pub seed: u64,
    /// Multiply the angular factors of light l by cos θ_l: with the cosine flag set, the same
    /// BTF as the unscaled factors with the flag clear (linear colour models).
    pub scale_angular_by_cos: bool,
}

impl Default for Spec {
    fn default() -> Spec {
        let deg = |t: f32, p: f32| (t.to_radians(), p.to_radians());
        Spec {
            sig: "!DFMF08FCR",
            meta_version: 4,
            cosine_flag: true,
            xml: "<btf/>",
            lights: vec![
                deg(0.0, 0.0),
                deg(30.0, 0.0),
                deg(30.0, 90.0),
                deg(30.0, 180.0),
                deg(30.0, -90.0),
            ],
            views: vec![
                deg(0.0, 0.0),
                deg(45.0, 15.0),
                deg(45.0, 135.0),
                deg(45.0, -105.0),
            ],
            width: 3,
            height: 2,
            rotations: 2,
            scalar: 4,
            swapped: false,
            model: 0,
            k: [3, 2, 4],
            fmf_version: 2,
            drr: 0,
            height_map: (2, 3),
            pca_matrix: [[0.6, 0.3, 0.1], [-0.2, 0.9, 0.3], [0.1, -0.4, 1.1]],
            pca_mean: [0.25, 0.5, 0.125],
            seed: 1,
            scale_angular_by_cos: false,
        }
    }
}

/// The factor matrices as stored (row-major), in f64 exactly as the file's scalars decode.
#[derive(Clone, Debug)]
pub struct Stored {
    pub u: Vec<f64>,
    pub sxv: Vec<f64>,
    pub k: usize,
}

/// A built file with its factors and where each section starts.
pub struct Built {
    pub bytes: Vec<u8>,
    pub factors: Vec<Stored>,
    /// (section name, byte offset where it starts).
    pub sections: Vec<(&'static str, usize)>,
}

/// Offsets of fields a test corrupts.
impl Built {
    pub fn section(&self, name: &str) -> usize {
        self.sections
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("no section {name}"))
            .1
    }
}

/// A value in [-1, 1] with 8 fractional bits (exact in half precision).
fn value(seed: u64, i: u64) -> f64 {
    let mut z = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ i.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    ((z % 513) as f64 - 256.0) / 256.0
}

fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_f32(b: &mut Vec<u8>, v: f32) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_scalar(b: &mut Vec<u8>, size: u8, v: f64) {
    match size {
        2 => b.extend_from_slice(&half::f16::from_f64(v).to_le_bytes()),
        4 => b.extend_from_slice(&(v as f32).to_le_bytes()),
        _ => b.extend_from_slice(&v.to_le_bytes()),
    }
}

fn is_fmf(sig: &str) -> bool {
    sig.starts_with("!FMF")
}

/// Builds the file.
pub fn build(s: &Spec) -> Built {
    let mut b = Vec::new();
    let mut sections = Vec::new();
    b.extend_from_slice(s.sig.as_bytes());
    // Meta data.
    sections.push(("meta", b.len()));
    let mut m = Vec::new();
    put_u32(&mut m, s.meta_version);
    for text in ["Bonn dome 1", "test sensor", "LED"] {
        let mut f = [0u8; 80];
        f[..text.len()].copy_from_slice(text.as_bytes());
        m.extend_from_slice(&f);
    }
    put_f32(&mut m, 4.0);
    for v in [1.0f32, 1.0, 1.0] {
        put_f32(&mut m, v);
    }
    if s.meta_version > 1 {
        put_u32(&mut m, s.cosine_flag as u32);
    }
    if s.meta_version > 2 {
        put_u32(&mut m, s.xml.len() as u32);
        m.extend_from_slice(s.xml.as_bytes());
    }
    if s.meta_version > 3 {
        put_u32(&mut m, 3);
        for n in ["R", "G", "B"] {
            put_u32(&mut m, n.len() as u32);
            m.extend_from_slice(n.as_bytes());
        }
    }
    put_u32(&mut b, m.len() as u32 + 4);
    b.extend_from_slice(&m);
    // Sampling.
    sections.push(("sampling", b.len()));
    put_u32(&mut b, s.views.len() as u32);
    for &(t, p) in &s.views {
        put_f32(&mut b, t);
        put_f32(&mut b, p);
        put_u32(&mut b, s.lights.len() as u32);
        for &(lt, lp) in &s.lights {
            put_f32(&mut b, lt);
            put_f32(&mut b, lp);
        }
    }
    sections.push(("size", b.len()));
    put_u32(&mut b, s.width);
    put_u32(&mut b, s.height);
    if s.sig.ends_with('R') {
        sections.push(("rotations", b.len()));
        put_u32(&mut b, s.rotations);
        for r in 0..s.rotations {
            for i in 0..9 {
                put_f32(&mut b, if i % 4 == 0 { 1.0 } else { r as f32 * 0.01 });
            }
        }
    }
    let angular = s.lights.len() * s.views.len();
    let spatial = (s.width * s.height) as usize;
    let mut factors = Vec::new();
    let nl = s.lights.len();
    let fmf = is_fmf(s.sig);
    let cos: Vec<f64> = s.lights.iter().map(|l| (l.0 as f64).cos()).collect();
    // The light of angular row r (FMF's U rows are channel-fastest).
    let light_of = |r: usize| {
        if fmf && !s.swapped {
            (r / 3) % nl
        } else {
            r % nl
        }
    };
    let block = |b: &mut Vec<u8>, k: usize, rows: usize, cols: usize, seed: u64, scale: f64| {
        let mut u: Vec<f64> = (0..rows * k)
            .map(|i| value(seed, i as u64) * scale)
            .collect();
        let mut sxv: Vec<f64> = (0..cols * k)
            .map(|i| value(seed + 1000, i as u64))
            .collect();
        if s.scale_angular_by_cos {
            let (m, n) = if s.swapped {
                (&mut sxv, cols)
            } else {
                (&mut u, rows)
            };
            for r in 0..n {
                for v in &mut m[r * k..(r + 1) * k] {
                    *v *= cos[light_of(r)];
                }
            }
        }
        for i in 0..k {
            put_scalar(b, s.scalar, 1.0 + i as f64);
        }
        for &v in &u {
            put_scalar(b, s.scalar, v);
        }
        for &v in &sxv {
            put_scalar(b, s.scalar, v);
        }
        Stored { u, sxv, k }
    };
    // Log models: smaller angular values keep exp() moderate.
    let scale = if s.model >= 9 || s.drr != 0 { 0.5 } else { 1.0 };
    if is_fmf(s.sig) {
        sections.push(("body", b.len()));
        if s.sig == "!FMF12FCER" {
            b.push(s.fmf_version);
            if s.fmf_version >= 1 {
                put_u32(&mut b, s.drr);
            }
            if s.fmf_version >= 2 {
                put_u32(&mut b, s.height_map.0);
                put_u32(&mut b, s.height_map.1);
                for i in 0..s.height_map.0 * s.height_map.1 {
                    b.extend_from_slice(&half::f16::from_f32(i as f32).to_le_bytes());
                }
            }
        }
        let k = s.k[0];
        put_u32(&mut b, k as u32);
        sections.push(("channel 0", b.len()));
        b.push(s.scalar);
        put_u32(&mut b, k as u32);
        let (rows, cols) = if s.swapped {
            (3 * spatial, angular)
        } else {
            (3 * angular, spatial)
        };
        put_u32(&mut b, rows as u32);
        put_u32(&mut b, cols as u32);
        sections.push(("matrices 0", b.len()));
        factors.push(block(&mut b, k, rows, cols, s.seed, scale));
    } else {
        sections.push(("body", b.len()));
        put_u32(&mut b, s.k.iter().copied().max().unwrap() as u32);
        b.extend_from_slice(&s.model.to_le_bytes());
        for v in s.pca_mean {
            put_f32(&mut b, v);
        }
        for row in s.pca_matrix {
            for v in row {
                put_f32(&mut b, v);
            }
        }
        let names = ["channel 0", "channel 1", "channel 2"];
        let mats = ["matrices 0", "matrices 1", "matrices 2"];
        for c in 0..3 {
            sections.push((names[c], b.len()));
            let k = s.k[c];
            b.push(s.scalar);
            put_u32(&mut b, k as u32);
            let (rows, cols) = if s.swapped {
                (spatial, angular)
            } else {
                (angular, spatial)
            };
            put_u32(&mut b, rows as u32);
            put_u32(&mut b, cols as u32);
            sections.push((mats[c], b.len()));
            factors.push(block(&mut b, k, rows, cols, s.seed + 7 * c as u64, scale));
        }
    }
    sections.push(("end", b.len()));
    Built {
        bytes: b,
        factors,
        sections,
    }
}

const EPS: f64 = 1e-5;

fn mat(m: [[f64; 3]; 3], c: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * c[0] + m[i][1] * c[1] + m[i][2] * c[2])
}

/// btflib's decode of texel (x, y) under light l, view v: factors, colour model (or FMF's
/// dynamic-range reduction), then the cosine rule of our B (× cos θ_l when the flag is 0).
pub fn decode(s: &Spec, built: &Built, l: usize, v: usize, x: usize, y: usize) -> [f64; 3] {
    let nl = s.lights.len();
    let w = s.width as usize;
    let lv = l + nl * v;
    let xy = x + w * y;
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    let mut c = [0f64; 3];
    if is_fmf(s.sig) {
        let f = &built.factors[0];
        let k = f.k;
        for (ch, out) in c.iter_mut().enumerate() {
            *out = if s.swapped {
                dot(&f.sxv[lv * k..][..k], &f.u[(ch + 3 * xy) * k..][..k])
            } else {
                dot(&f.u[(ch + 3 * lv) * k..][..k], &f.sxv[xy * k..][..k])
            };
        }
        if s.sig == "!FMF12FCER" && s.fmf_version >= 1 && s.drr != 0 {
            c = c.map(|v| v.exp() - EPS);
        }
    } else {
        for (ch, out) in c.iter_mut().enumerate() {
            let f = &built.factors[ch];
            let k = f.k;
            *out = if s.swapped {
                dot(&f.sxv[lv * k..][..k], &f.u[xy * k..][..k])
            } else {
                dot(&f.u[lv * k..][..k], &f.sxv[xy * k..][..k])
            };
        }
        let yuv = [
            [1.0, 0.0, 1.13983],
            [1.0, -0.39465, -0.5806],
            [1.0, 2.03211, 0.0],
        ];
        let ycocg = [[1.0, 1.0, -1.0], [1.0, 0.0, 1.0], [1.0, -1.0, -1.0]];
        c = match s.model {
            0 => c,
            1 => mat(yuv, c),
            3 => {
                let m = s.pca_matrix.map(|r| r.map(|v| v as f64));
                // Row vector times M, plus the mean.
                [0, 1, 2].map(|j| {
                    c[0] * m[0][j] + c[1] * m[1][j] + c[2] * m[2][j] + s.pca_mean[j] as f64
                })
            }
            4 => mat(ycocg, c),
            9 => mat(yuv, [c[0].exp() - EPS, c[1], c[2]]),
            10 => {
                let sl = |v: f64| {
                    if v == 0.0 {
                        0.0
                    } else {
                        v.signum() * (v.abs() + EPS.ln()).exp()
                    }
                };
                mat(yuv, [c[0].exp() - EPS, sl(c[1]), sl(c[2])])
            }
            11 => {
                let yy = c[0].exp() - EPS;
                mat(yuv, [yy, c[1] * (yy + EPS), c[2] * (yy + EPS)])
            }
            12 => c.map(|v| v.exp() - EPS),
            m => panic!("model {m}"),
        };
    }
    let has_flag = s.meta_version > 1 && s.cosine_flag;
    if !has_flag {
        let cos = (s.lights[l].0 as f64).cos();
        c = c.map(|v| v * cos);
    }
    c
}
