//! The writer of Bonn's DFMF files (`!DFMF08FCR`; layout in shared research btf-formats.md §1.3, after
//! btflib's `write_ubo_dfmf.m`): the common header (meta data version 4, the bidirectional sampling with
//! the light list repeated per view, the texture size, an empty rotations block), then per channel the
//! singular values, U (rows = lights · views, row-major) and S·Vᵀ transposed (rows = texels, row-major).
//!
//! Factors are stored as IEEE half floats, as Bonn's files are; a channel whose factors do not fit half
//! precision (|x| > 65504) is stored as 32-bit floats instead, which btflib reads as well.

use crate::BtfError;
use std::io::Write;
use std::path::Path;

/// The signature this writer produces.
pub const DFMF_SIGNATURE: &[u8; 10] = b"!DFMF08FCR";

/// Bytes of each of the three fixed-length meta data strings.
const META_STRING: usize = 80;

/// The largest finite half float.
const HALF_MAX: f32 = 65504.0;

/// One channel's factors: value(row, col) = Σ_k u[row][k] · sxv[col][k].
#[derive(Debug, Clone, PartialEq)]
pub struct DfmfChannel {
    /// Components K.
    pub components: usize,
    /// Singular values (K); informative only, `sxv` already includes them.
    pub sigma: Vec<f32>,
    /// Angular factors, rows × K row-major; row = light + lights · view.
    pub u: Vec<f32>,
    /// Spatial factors, cols × K row-major; col = x + width · y, y = 0 the image's top row.
    pub sxv: Vec<f32>,
}

impl DfmfChannel {
    /// Bytes per stored value: 2 (half) when every factor fits half precision, else 4.
    pub fn scalar_size(&self) -> u8 {
        let fits = |v: &[f32]| v.iter().all(|x| x.abs() <= HALF_MAX);
        if fits(&self.sigma) && fits(&self.u) && fits(&self.sxv) {
            2
        } else {
            4
        }
    }

    /// The channel as a reader will see it: every value rounded to the stored precision.
    pub fn as_stored(&self) -> DfmfChannel {
        let r = |v: &[f32]| -> Vec<f32> {
            if self.scalar_size() == 2 {
                v.iter().map(|&x| half::f16::from_f32(x).to_f32()).collect()
            } else {
                v.to_vec()
            }
        };
        DfmfChannel {
            components: self.components,
            sigma: r(&self.sigma),
            u: r(&self.u),
            sxv: r(&self.sxv),
        }
    }

    /// value(row, col) from these factors.
    pub fn value(&self, row: usize, col: usize) -> f32 {
        let k = self.components;
        let (u, s) = (&self.u[row * k..][..k], &self.sxv[col * k..][..k]);
        u.iter().zip(s).map(|(a, b)| a * b).sum()
    }
}

/// Everything a DFMF file holds.
#[derive(Debug, Clone, PartialEq)]
pub struct DfmfFile {
    /// Free text of the measurement setup (at most 80 bytes are kept).
    pub measurement_setup: String,
    /// Pixels per millimetre of the texture (0 when unknown).
    pub ppmm: f32,
    /// 1 when the values include cos θ_light (btf-trace's B), 0 when they do not.
    pub cosine_flag: u32,
    /// The measurement XML string (free text).
    pub xml: String,
    /// Names of the decoded channels.
    pub channel_names: Vec<String>,
    /// Light directions (θ, φ) in radians, Bonn's azimuth convention.
    pub lights: Vec<(f32, f32)>,
    /// View directions (θ, φ) in radians, Bonn's azimuth convention.
    pub views: Vec<(f32, f32)>,
    /// Texture width in texels.
    pub width: u32,
    /// Texture height in texels.
    pub height: u32,
    /// The colour model id (see [`super::ColorModel::id`]).
    pub color_model: i32,
    /// Mean colour (used by colour model 3 only).
    pub color_mean: [f32; 3],
    /// Colour transform, row-major (used by colour model 3 only).
    pub color_transform: [[f32; 3]; 3],
    /// One entry per channel.
    pub channels: Vec<DfmfChannel>,
}

impl DfmfFile {
    /// Checks that the sizes agree and every value is finite.
    pub fn validate(&self) -> Result<(), BtfError> {
        let bad = |m: String| BtfError::Options(format!("DFMF writer: {m}"));
        let rows = self.lights.len() * self.views.len();
        let cols = self.width as usize * self.height as usize;
        if rows == 0 || cols == 0 {
            return Err(bad(format!(
                "empty BTF ({} lights, {} views, {}×{} texels)",
                self.lights.len(),
                self.views.len(),
                self.width,
                self.height
            )));
        }
        if self.channels.len() != self.channel_names.len() {
            return Err(bad(format!(
                "{} channels but {} channel names",
                self.channels.len(),
                self.channel_names.len()
            )));
        }
        for (i, c) in self.channels.iter().enumerate() {
            let k = c.components;
            if k == 0 || c.sigma.len() != k || c.u.len() != rows * k || c.sxv.len() != cols * k {
                return Err(bad(format!(
                    "channel {i}: K = {k}, {} singular values, U has {} values (want {}), SxV has {} (want {})",
                    c.sigma.len(),
                    c.u.len(),
                    rows * k,
                    c.sxv.len(),
                    cols * k
                )));
            }
            if !c
                .sigma
                .iter()
                .chain(&c.u)
                .chain(&c.sxv)
                .all(|x| x.is_finite())
            {
                return Err(bad(format!(
                    "channel {i} has a non-finite factor; the input holds NaN or infinite values"
                )));
            }
        }
        Ok(())
    }

    /// The file's size in bytes.
    pub fn byte_size(&self) -> u64 {
        let mut v = Vec::new();
        self.write_header(&mut v).expect("writing to memory");
        let mut n = v.len() as u64;
        for c in &self.channels {
            let s = c.scalar_size() as u64;
            n += 1 + 12 + s * (c.sigma.len() + c.u.len() + c.sxv.len()) as u64;
        }
        n
    }

    /// Writes the file to `w`.
    pub fn write_to(&self, w: &mut impl Write) -> Result<(), std::io::Error> {
        self.write_header(w)?;
        for c in &self.channels {
            let size = c.scalar_size();
            w.write_all(&[size])?;
            let rows = self.lights.len() * self.views.len();
            let cols = self.width as usize * self.height as usize;
            for n in [c.components, rows, cols] {
                w.write_all(&(n as u32).to_le_bytes())?;
            }
            let mut buf = Vec::with_capacity(1 << 16);
            for part in [&c.sigma, &c.u, &c.sxv] {
                for chunk in part.chunks(1 << 14) {
                    buf.clear();
                    for &x in chunk {
                        if size == 2 {
                            buf.extend_from_slice(&half::f16::from_f32(x).to_le_bytes());
                        } else {
                            buf.extend_from_slice(&x.to_le_bytes());
                        }
                    }
                    w.write_all(&buf)?;
                }
            }
        }
        Ok(())
    }

    /// Writes the file atomically and durably ([`fileio::AtomicFile`]).
    pub fn save(&self, path: &Path) -> Result<(), BtfError> {
        self.validate()?;
        if path.file_name().is_none() {
            return Err(BtfError::Options(format!(
                "{}: not a file name",
                path.display()
            )));
        }
        let write = || -> Result<(), std::io::Error> {
            let mut f = fileio::AtomicFile::new(path)?;
            let mut w = std::io::BufWriter::with_capacity(1 << 20, f.file());
            self.write_to(&mut w)?;
            w.flush()?;
            drop(w);
            f.commit()
        };
        write().map_err(|e| BtfError::io(path, &e))
    }

    /// Signature, meta data, sampling, size, rotations and the DFMF colour block.
    fn write_header(&self, w: &mut impl Write) -> Result<(), std::io::Error> {
        w.write_all(DFMF_SIGNATURE)?;
        // Meta data, version 4. `size` counts from itself to the end of the block (btflib checks it).
        let mut meta = Vec::new();
        meta.extend_from_slice(&4u32.to_le_bytes());
        for s in [self.measurement_setup.as_str(), "", ""] {
            let mut field = [0u8; META_STRING];
            let b = truncate_utf8(s, META_STRING - 1);
            field[..b.len()].copy_from_slice(b);
            meta.extend_from_slice(&field);
        }
        meta.extend_from_slice(&self.ppmm.to_le_bytes());
        for _ in 0..3 {
            meta.extend_from_slice(&1f32.to_le_bytes());
        }
        meta.extend_from_slice(&self.cosine_flag.to_le_bytes());
        meta.extend_from_slice(&(self.xml.len() as u32).to_le_bytes());
        meta.extend_from_slice(self.xml.as_bytes());
        meta.extend_from_slice(&(self.channel_names.len() as u32).to_le_bytes());
        for n in &self.channel_names {
            meta.extend_from_slice(&(n.len() as u32).to_le_bytes());
            meta.extend_from_slice(n.as_bytes());
        }
        w.write_all(&(meta.len() as u32 + 4).to_le_bytes())?;
        w.write_all(&meta)?;
        // Bidirectional sampling: per view its direction, then the whole light list.
        let mut s = Vec::new();
        s.extend_from_slice(&(self.views.len() as u32).to_le_bytes());
        for &(tv, pv) in &self.views {
            s.extend_from_slice(&tv.to_le_bytes());
            s.extend_from_slice(&pv.to_le_bytes());
            s.extend_from_slice(&(self.lights.len() as u32).to_le_bytes());
            for &(tl, pl) in &self.lights {
                s.extend_from_slice(&tl.to_le_bytes());
                s.extend_from_slice(&pl.to_le_bytes());
            }
        }
        s.extend_from_slice(&self.width.to_le_bytes());
        s.extend_from_slice(&self.height.to_le_bytes());
        // The `R` of the signature: a rotations block, here empty.
        s.extend_from_slice(&0u32.to_le_bytes());
        // DFMF: maximum K, colour model, mean, transform.
        let k = self
            .channels
            .iter()
            .map(|c| c.components)
            .max()
            .unwrap_or(0);
        s.extend_from_slice(&(k as u32).to_le_bytes());
        s.extend_from_slice(&self.color_model.to_le_bytes());
        for x in self.color_mean {
            s.extend_from_slice(&x.to_le_bytes());
        }
        for row in self.color_transform {
            for x in row {
                s.extend_from_slice(&x.to_le_bytes());
            }
        }
        w.write_all(&s)
    }
}

/// The longest prefix of `s` of at most `max` bytes that ends on a character boundary.
fn truncate_utf8(s: &str, max: usize) -> &[u8] {
    let mut end = s.len().min(max);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s.as_bytes()[..end]
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A minimal reader of exactly what [`DfmfFile::write_to`] produces, written from the layout in
    /// btf-formats.md §1.3 (not from the writer), for tests until the crate's own reader reads it.
    pub(crate) fn parse(b: &[u8]) -> DfmfFile {
        let mut p = 0usize;
        let mut take = |n: usize| {
            let s = &b[p..p + n];
            p += n;
            s
        };
        assert_eq!(take(10), DFMF_SIGNATURE);
        let u32_ = |s: &[u8]| u32::from_le_bytes(s.try_into().unwrap());
        let f32_ = |s: &[u8]| f32::from_le_bytes(s.try_into().unwrap());
        let meta_start = 10;
        let size = u32_(take(4)) as usize;
        assert_eq!(u32_(take(4)), 4, "meta version");
        let setup = take(80).to_vec();
        let _sensor = take(80);
        let _light = take(80);
        let ppmm = f32_(take(4));
        let scale: Vec<f32> = (0..3).map(|_| f32_(take(4))).collect();
        assert_eq!(scale, [1.0; 3]);
        let cosine_flag = u32_(take(4));
        let xml_len = u32_(take(4)) as usize;
        let xml = String::from_utf8(take(xml_len).to_vec()).unwrap();
        let nch = u32_(take(4)) as usize;
        let channel_names: Vec<String> = (0..nch)
            .map(|_| {
                let n = u32_(take(4)) as usize;
                String::from_utf8(take(n).to_vec()).unwrap()
            })
            .collect();
        let _ = meta_start;
        let nv = u32_(take(4)) as usize;
        let mut views = Vec::new();
        let mut lights: Vec<(f32, f32)> = Vec::new();
        for v in 0..nv {
            views.push((f32_(take(4)), f32_(take(4))));
            let nl = u32_(take(4)) as usize;
            let l: Vec<(f32, f32)> = (0..nl).map(|_| (f32_(take(4)), f32_(take(4)))).collect();
            if v == 0 {
                lights = l;
            } else {
                assert_eq!(l, lights, "the light list repeats per view");
            }
        }
        let width = u32_(take(4));
        let height = u32_(take(4));
        assert_eq!(u32_(take(4)), 0, "no rotations");
        let kmax = u32_(take(4)) as usize;
        let color_model = i32::from_le_bytes(take(4).try_into().unwrap());
        let color_mean = [0, 1, 2].map(|_| f32_(take(4)));
        let color_transform = [0, 1, 2].map(|_| [0, 1, 2].map(|_| f32_(take(4))));
        let mut channels = Vec::new();
        for _ in 0..nch {
            let ss = take(1)[0] as usize;
            let k = u32_(take(4)) as usize;
            let rows = u32_(take(4)) as usize;
            let cols = u32_(take(4)) as usize;
            assert_eq!(rows, lights.len() * views.len());
            assert_eq!(cols, (width * height) as usize);
            assert!(k <= kmax);
            let mut read = |n: usize| -> Vec<f32> {
                (0..n)
                    .map(|_| match ss {
                        2 => half::f16::from_le_bytes(take(2).try_into().unwrap()).to_f32(),
                        4 => f32_(take(4)),
                        _ => panic!("scalar size {ss}"),
                    })
                    .collect()
            };
            channels.push(DfmfChannel {
                components: k,
                sigma: read(k),
                u: read(rows * k),
                sxv: read(cols * k),
            });
        }
        assert_eq!(p, b.len(), "trailing bytes");
        let end = setup.iter().position(|&c| c == 0).unwrap_or(80);
        let f = DfmfFile {
            measurement_setup: String::from_utf8(setup[..end].to_vec()).unwrap(),
            ppmm,
            cosine_flag,
            xml,
            channel_names,
            lights,
            views,
            width,
            height,
            color_model,
            color_mean,
            color_transform,
            channels,
        };
        // The meta block's size field counts from itself to the sampling.
        let mut v = Vec::new();
        f.write_header(&mut v).unwrap();
        assert_eq!(u32_(&v[10..14]) as usize, size);
        f
    }

    fn sample() -> DfmfFile {
        let (nl, nv, w, h) = (3, 2, 4, 2);
        let ch = |k: usize, scale: f32| DfmfChannel {
            components: k,
            sigma: (0..k).map(|i| 2.0 - i as f32 * 0.5).collect(),
            u: (0..nl * nv * k).map(|i| (i as f32 * 0.37).sin()).collect(),
            sxv: (0..w * h * k)
                .map(|i| scale * (i as f32 * 0.11).cos())
                .collect(),
        };
        DfmfFile {
            measurement_setup: "btf-trace compress".into(),
            ppmm: 0.0,
            cosine_flag: 1,
            xml: "<btf-trace/>".into(),
            channel_names: vec!["R".into(), "G".into(), "B".into()],
            lights: vec![(0.0, 0.0), (0.5, -1.0), (0.5, 2.0)],
            views: vec![(0.0, 0.0), (1.0, 3.0)],
            width: w as u32,
            height: h as u32,
            color_model: 11,
            color_mean: [0.0; 3],
            color_transform: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            channels: vec![ch(2, 1.0), ch(3, 1e5), ch(1, 0.25)],
        }
    }

    #[test]
    fn written_files_parse_back_to_the_stored_values() {
        let f = sample();
        f.validate().unwrap();
        let mut bytes = Vec::new();
        f.write_to(&mut bytes).unwrap();
        assert_eq!(bytes.len() as u64, f.byte_size());
        let g = parse(&bytes);
        // Half for channels 0 and 2; channel 1 does not fit half precision and is stored as f32.
        assert_eq!(
            f.channels
                .iter()
                .map(|c| c.scalar_size())
                .collect::<Vec<_>>(),
            [2, 4, 2]
        );
        let want = DfmfFile {
            channels: f.channels.iter().map(|c| c.as_stored()).collect(),
            ..f.clone()
        };
        assert_eq!(g, want);
        // Half rounding is within 2^-11 relative.
        for (a, b) in f.channels[0].u.iter().zip(&g.channels[0].u) {
            assert!((a - b).abs() <= a.abs() * 4.9e-4 + 6e-8);
        }
    }

    #[test]
    fn bad_factors_are_refused_and_saving_is_atomic() {
        let mut f = sample();
        f.channels[0].u[3] = f32::NAN;
        assert!(f.validate().unwrap_err().to_string().contains("non-finite"));
        let mut g = sample();
        g.channels[1].sxv.pop();
        assert!(g.validate().unwrap_err().to_string().contains("channel 1"));

        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("a.btf");
        std::fs::write(&out, b"old").unwrap();
        // A failed save leaves the old file and no temporary behind.
        assert!(f.save(&out).is_err());
        assert_eq!(std::fs::read(&out).unwrap(), b"old");
        sample().save(&out).unwrap();
        assert_eq!(parse(&std::fs::read(&out).unwrap()).channels.len(), 3);
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
    }
}
