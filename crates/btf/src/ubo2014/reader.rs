//! The byte-level reader of Bonn `.btf` files: a cursor that knows how many bytes the file has
//! left and checks every claimed count against it before allocating (btflib `read_*.m`, see
//! `shared/research/btf-formats.md` §1.3).

use super::color::ColorModel;
use crate::BtfError;
use std::io::Read;
use std::path::Path;

/// The longest signature (`!DFMF08FCR`, `!FMF12FCER`, `!BDIF06R2!`).
const MAX_SIGNATURE: usize = 10;

/// The signatures of Bonn's formats, longest first so that a prefix never wins over its
/// extension (btflib `identify_signature.m` takes the longest match).
const SIGNATURES: &[(&str, Kind)] = &[
    ("!DFMF08FCR", Kind::Dfmf),
    ("!FMF12FCER", Kind::FmfExtended),
    ("!BDIF06R2!", Kind::Bdi),
    ("!FMF06FCR", Kind::Fmf),
    ("!PVF06FCR", Kind::Pvf),
    ("!FMF06FC", Kind::Fmf),
    ("!PVF06FC", Kind::Pvf),
];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Dfmf,
    Fmf,
    FmfExtended,
    Pvf,
    Bdi,
}

/// Which factorisation a file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// Decorrelated full matrix factorisation: one factorisation per colour channel.
    Dfmf,
    /// Full matrix factorisation: one factorisation of all channels (rows channel-fastest).
    Fmf,
}

/// The common header's meta data block.
#[derive(Debug, Clone, PartialEq)]
pub struct MetaData {
    /// Meta data version (1–4).
    pub version: u32,
    /// `measurement_setup` (80 bytes, NUL-trimmed).
    pub measurement_setup: String,
    /// `image_sensor`.
    pub image_sensor: String,
    /// `light_source`.
    pub light_source: String,
    /// Pixels per millimetre.
    pub ppmm: f32,
    /// `rgb_scale_factor`.
    pub rgb_scale_factor: [f32; 3],
    /// Whether cos θ_l is already multiplied into the data (version ≥ 2; false before).
    pub cosine_flag: bool,
    /// The XML block (version ≥ 3).
    pub xml: String,
    /// Channel names (version ≥ 4; `R`, `G`, `B` before).
    pub channel_names: Vec<String>,
}

/// One factor matrix pair as stored: `U` (rows × K) and `S·Vᵀ` (cols × K), row-major, converted
/// to f32 and checked finite.
pub(crate) struct StoredFactors {
    pub scalar_size: u8,
    pub components: usize,
    pub rows: usize,
    pub cols: usize,
    pub u: Vec<f32>,
    pub sxv: Vec<f32>,
}

/// Everything a Bonn `.btf` file says, with the factors converted to f32.
pub(crate) struct Parsed {
    pub signature: &'static str,
    pub layout: Layout,
    pub meta: MetaData,
    /// View directions (θ, φ) in radians, file order.
    pub views: Vec<(f32, f32)>,
    /// Light directions (θ, φ) in radians (the first view's list; every view has the same count).
    pub lights: Vec<(f32, f32)>,
    pub width: u32,
    pub height: u32,
    pub rotations: Vec<[[f32; 3]; 3]>,
    /// DFMF's colour model; RGB or log RGB (dynamic-range reduction) for FMF.
    pub color_model: ColorModel,
    /// FMF's dynamic-range reduction method (0 = none).
    pub dynamic_range_reduction: u32,
    /// FMF height map size, when present (skipped).
    pub height_map: Option<(u32, u32)>,
    /// DFMF: one per channel; FMF: one for all channels.
    pub factors: Vec<StoredFactors>,
    /// Bytes after the last matrix (ignored, as btflib does).
    pub trailing_bytes: u64,
}

/// A read position in a file of known length.
struct Cursor<'p> {
    inner: Box<dyn Read + 'p>,
    pos: u64,
    len: u64,
    path: &'p Path,
}

impl Cursor<'_> {
    fn err(&self, message: String) -> BtfError {
        BtfError::Format {
            path: self.path.to_path_buf(),
            message,
        }
    }

    fn left(&self) -> u64 {
        self.len.saturating_sub(self.pos)
    }

    /// Errors unless `n` more bytes are in the file (before anything is allocated for them).
    fn need(&self, n: Option<u64>, what: &str) -> Result<u64, BtfError> {
        match n {
            Some(n) if n <= self.left() => Ok(n),
            Some(n) => Err(self.err(format!(
                "truncated: {what} needs {n} bytes at offset {}, but the file ends after {} more",
                self.pos,
                self.left()
            ))),
            None => Err(self.err(format!(
                "{what} at offset {}: the sizes in the header overflow (a corrupt header)",
                self.pos
            ))),
        }
    }

    fn read_exact(&mut self, buf: &mut [u8], what: &str) -> Result<(), BtfError> {
        self.need(Some(buf.len() as u64), what)?;
        self.inner.read_exact(buf).map_err(|e| {
            self.err(format!(
                "reading {what} at offset {}: {e} (the file is shorter than it was)",
                self.pos
            ))
        })?;
        self.pos += buf.len() as u64;
        Ok(())
    }

    fn skip(&mut self, n: u64, what: &str) -> Result<(), BtfError> {
        self.need(Some(n), what)?;
        let copied = std::io::copy(&mut (&mut self.inner).take(n), &mut std::io::sink())
            .map_err(|e| self.err(format!("reading {what}: {e}")))?;
        if copied != n {
            return Err(self.err(format!("truncated while skipping {what}")));
        }
        self.pos += n;
        Ok(())
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], BtfError> {
        let mut b = [0u8; N];
        self.read_exact(&mut b, what)?;
        Ok(b)
    }

    fn u8(&mut self, what: &str) -> Result<u8, BtfError> {
        Ok(self.array::<1>(what)?[0])
    }

    fn u32(&mut self, what: &str) -> Result<u32, BtfError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    fn i32(&mut self, what: &str) -> Result<i32, BtfError> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    fn f32(&mut self, what: &str) -> Result<f32, BtfError> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }

    fn f32s<const N: usize>(&mut self, what: &str) -> Result<[f32; N], BtfError> {
        let mut out = [0f32; N];
        for v in &mut out {
            *v = self.f32(what)?;
        }
        Ok(out)
    }

    /// A counted string of `n` bytes (checked against the file first), NUL-trimmed.
    fn string(&mut self, n: u64, what: &str) -> Result<String, BtfError> {
        let n = self.need(Some(n), what)?;
        let mut b = vec![0u8; n as usize];
        self.read_exact(&mut b, what)?;
        Ok(text(&b))
    }

    /// `rows` × `cols` scalars of `size` bytes, row-major, to f32; every value must be finite.
    fn matrix(
        &mut self,
        rows: usize,
        cols: usize,
        size: u8,
        what: &str,
    ) -> Result<Vec<f32>, BtfError> {
        let count = (rows as u64).checked_mul(cols as u64);
        let bytes = self.need(count.and_then(|c| c.checked_mul(size as u64)), what)?;
        let count = (bytes / size as u64) as usize;
        let mut out = Vec::with_capacity(count);
        let mut buf = vec![0u8; (64 << 10) / size as usize * size as usize];
        let mut left = bytes as usize;
        while left > 0 {
            let chunk = left.min(buf.len());
            self.read_exact(&mut buf[..chunk], what)?;
            let b = &buf[..chunk];
            match size {
                2 => out.extend(
                    b.chunks_exact(2)
                        .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32()),
                ),
                4 => out.extend(
                    b.chunks_exact(4)
                        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])),
                ),
                _ => out.extend(b.chunks_exact(8).map(|c| {
                    f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]) as f32
                })),
            }
            left -= chunk;
        }
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            return Err(self.err(format!(
                "{what}: value {} at row {}, column {} is not finite (NaN or ±inf); the file is corrupt",
                out[i],
                i / cols.max(1),
                i % cols.max(1)
            )));
        }
        Ok(out)
    }
}

/// Bytes as text up to the first NUL (lossy).
fn text(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).trim().to_string()
}

fn scalar_size(c: &Cursor<'_>, size: u8, what: &str) -> Result<u8, BtfError> {
    match size {
        2 | 4 | 8 => Ok(size),
        s => Err(c.err(format!(
            "{what}: scalar size {s} (Bonn files store 2 = half, 4 = float or 8 = double)"
        ))),
    }
}

/// Reads a whole file from `r`, which holds `len` bytes; `path` is for messages.
pub(crate) fn parse(r: impl Read, len: u64, path: &Path) -> Result<Parsed, BtfError> {
    let mut c = Cursor {
        inner: Box::new(r),
        pos: 0,
        len,
        path,
    };
    // The signature: read what the longest one needs (or the whole file when shorter), match the
    // longest, and hand the bytes after it back to the header reader.
    if len == 0 {
        return Err(c.err("the file is empty (0 bytes)".into()));
    }
    let n = (MAX_SIGNATURE as u64).min(len) as usize;
    let mut head = vec![0u8; n];
    c.read_exact(&mut head, "the signature")?;
    let Some(&(signature, kind)) = SIGNATURES
        .iter()
        .find(|(s, _)| head.starts_with(s.as_bytes()))
    else {
        let shown: String = head
            .iter()
            .map(|&b| if b.is_ascii_graphic() { b as char } else { '.' })
            .collect();
        return Err(c.err(format!(
            "not a Bonn BTF file btf-trace reads: it starts with \"{shown}\"; btf-trace reads the \
             factored formats !DFMF08FCR, !FMF12FCER, !FMF06FCR and !FMF06FC (UBO2014 .btf files)"
        )));
    };
    match kind {
        Kind::Pvf => {
            return Err(c.err(format!(
                "{signature} is Bonn's PVF format (per-view factorisation), which btf-trace does not read; \
                 convert it to DFMF with btflib, or to a folder of slices"
            )));
        }
        Kind::Bdi => {
            return Err(c.err(format!(
                "{signature} is Bonn's BDI format (uncompressed, chunked), which btf-trace does not read; \
                 export its slices to a folder (btflib decode_abrdf/decode_texture), then `btf-trace compress` it"
            )));
        }
        _ => {}
    }
    let rest = head.split_off(signature.len());
    c.pos = signature.len() as u64;
    let inner = std::mem::replace(&mut c.inner, Box::new(std::io::empty()));
    c.inner = Box::new(std::io::Cursor::new(rest).chain(inner));

    let meta = meta_data(&mut c)?;
    let (views, lights) = sampling(&mut c)?;
    let width = c.u32("the texture width")?;
    let height = c.u32("the texture height")?;
    if width == 0 || height == 0 {
        return Err(c.err(format!("texture size {width}×{height} is empty")));
    }
    let mut rotations = Vec::new();
    if signature.ends_with('R') {
        let n = c.u32("the rotation count")? as u64;
        c.need(n.checked_mul(36), "the rotations block")?;
        for _ in 0..n {
            let m: [f32; 9] = c.f32s("a rotation")?;
            rotations.push([[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]]);
        }
    }
    let channels = meta.channel_names.len();
    if channels != 3 {
        return Err(c.err(format!(
            "{channels} channels ({}); btf-trace renders RGB files (3 channels)",
            meta.channel_names.join(", ")
        )));
    }
    let angular = lights.len() * views.len();
    let spatial = width as usize * height as usize;
    let mut out = Parsed {
        signature,
        layout: Layout::Dfmf,
        meta,
        views,
        lights,
        width,
        height,
        rotations,
        color_model: ColorModel::Rgb,
        dynamic_range_reduction: 0,
        height_map: None,
        factors: Vec::new(),
        trailing_bytes: 0,
    };
    match kind {
        Kind::Dfmf => {
            let _components = c.u32("the component count")?;
            let code = c.i32("the colour model")?;
            let mean: [f32; 3] = c.f32s("the colour mean")?;
            let m: [f32; 9] = c.f32s("the colour transformation matrix")?;
            let matrix = [[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]];
            out.color_model = ColorModel::from_code(code, matrix, mean).ok_or_else(|| {
                c.err(format!(
                    "colour model {code}, which btf-trace does not decode (it reads 0 RGB, 1 YUV, 3 PCA, \
                     4 YCoCg, 9 Ylog_UV, 10 Ylog_Ulog_Vlog, 11 Ylog_UdivY_VdivY, 12 log RGB)"
                ))
            })?;
            for ch in 0..channels {
                let what = format!("channel {ch}");
                let f = factors(&mut c, &what, (angular, spatial), (spatial, angular))?;
                out.factors.push(f);
            }
        }
        Kind::Fmf | Kind::FmfExtended => {
            out.layout = Layout::Fmf;
            let version = if kind == Kind::FmfExtended {
                c.u8("the FMF header version")?
            } else {
                0
            };
            if version >= 3 {
                return Err(c.err(format!(
                    "FMF header version {version} (btflib and btf-trace read 0–2)"
                )));
            }
            if version >= 1 {
                out.dynamic_range_reduction = c.u32("the dynamic-range reduction method")?;
            }
            if version >= 2 {
                let hw = c.u32("the height map width")?;
                let hh = c.u32("the height map height")?;
                let n = (hw as u64)
                    .checked_mul(hh as u64)
                    .and_then(|n| n.checked_mul(2));
                let n = c.need(n, "the height map")?;
                c.skip(n, "the height map")?;
                if n > 0 {
                    out.height_map = Some((hw, hh));
                }
            }
            if out.dynamic_range_reduction != 0 {
                out.color_model = ColorModel::LogRgb;
            }
            let _components = c.u32("the component count")?;
            let f = factors(
                &mut c,
                "the factorisation",
                (channels * angular, spatial),
                (channels * spatial, angular),
            )?;
            out.factors.push(f);
        }
        _ => unreachable!("PVF and BDI are rejected above"),
    }
    out.trailing_bytes = c.left();
    Ok(out)
}

/// One channel's (DFMF) or the file's (FMF) factor block: scalar size, K, rows, cols, S, U, S·Vᵀ.
/// (rows, cols) must be what the header implies for U angular (`standard`) or U spatial
/// (`swapped`).
fn factors(
    c: &mut Cursor<'_>,
    what: &str,
    standard: (usize, usize),
    swapped: (usize, usize),
) -> Result<StoredFactors, BtfError> {
    // DFMF stores the scalar size first; FMF stores it after a component count (read by the
    // caller), so both start here with the size byte.
    let size = c.u8(&format!("{what}: scalar size"))?;
    let size = scalar_size(c, size, what)?;
    let k = c.u32(&format!("{what}: component count"))? as usize;
    let rows = c.u32(&format!("{what}: row count"))? as usize;
    let cols = c.u32(&format!("{what}: column count"))? as usize;
    if k == 0 {
        return Err(c.err(format!("{what}: 0 components")));
    }
    if (rows, cols) != standard && (rows, cols) != swapped {
        return Err(c.err(format!(
            "{what}: U has {rows} rows and S·Vᵀ {cols}, but the header's directions and texture size \
             give {} and {} (or {} and {} with U spatial)",
            standard.0, standard.1, swapped.0, swapped.1
        )));
    }
    // Check the whole block against the file before allocating any of it.
    let (k64, r64, c64) = (k as u64, rows as u64, cols as u64);
    let total = r64
        .checked_add(c64)
        .and_then(|n| n.checked_add(1))
        .and_then(|n| n.checked_mul(k64))
        .and_then(|n| n.checked_mul(size as u64));
    c.need(total, &format!("{what}: S, U and S·Vᵀ"))?;
    c.skip(k as u64 * size as u64, &format!("{what}: S"))?;
    let u = c.matrix(rows, k, size, &format!("{what}: U"))?;
    let sxv = c.matrix(cols, k, size, &format!("{what}: S·Vᵀ"))?;
    Ok(StoredFactors {
        scalar_size: size,
        components: k,
        rows,
        cols,
        u,
        sxv,
    })
}

fn meta_data(c: &mut Cursor<'_>) -> Result<MetaData, BtfError> {
    let start = c.pos;
    let size = c.u32("the meta data size")? as u64;
    c.need(Some(size.saturating_sub(4)), "the meta data block")?;
    let version = c.u32("the meta data version")?;
    if !(1..=4).contains(&version) {
        return Err(c.err(format!(
            "meta data version {version} (Bonn files have versions 1–4)"
        )));
    }
    let measurement_setup = c.string(80, "measurement_setup")?;
    let image_sensor = c.string(80, "image_sensor")?;
    let light_source = c.string(80, "light_source")?;
    let ppmm = c.f32("ppmm")?;
    let rgb_scale_factor = c.f32s("rgb_scale_factor")?;
    let cosine_flag = if version > 1 {
        c.u32("cosine_flag")? != 0
    } else {
        false
    };
    let xml = if version > 2 {
        let n = c.u32("the XML length")? as u64;
        c.string(n, "the XML block")?
    } else {
        String::new()
    };
    let channel_names = if version > 3 {
        let n = c.u32("the channel count")? as u64;
        c.need(n.checked_mul(4), "the channel names")?;
        let mut names = Vec::new();
        for i in 0..n {
            let len = c.u32("a channel name length")? as u64;
            names.push(c.string(len, &format!("channel name {i}"))?);
        }
        names
    } else {
        vec!["R".into(), "G".into(), "B".into()]
    };
    if c.pos - start != size {
        return Err(c.err(format!(
            "the meta data block says it is {size} bytes, but version {version}'s fields take {}",
            c.pos - start
        )));
    }
    Ok(MetaData {
        version,
        measurement_setup,
        image_sensor,
        light_source,
        ppmm,
        rgb_scale_factor,
        cosine_flag,
        xml,
        channel_names,
    })
}

/// Directions as (θ, φ) radians: every direction must be finite with θ in [0, π/2].
fn direction(c: &mut Cursor<'_>, what: &str) -> Result<(f32, f32), BtfError> {
    let [t, p] = c.f32s(what)?;
    if !t.is_finite() || !p.is_finite() || !(0.0..=std::f32::consts::FRAC_PI_2 + 1e-4).contains(&t)
    {
        return Err(c.err(format!(
            "{what}: (θ, φ) = ({t}, {p}) radians is not a direction of the upper hemisphere"
        )));
    }
    Ok((t, p))
}

type Sampling = (Vec<(f32, f32)>, Vec<(f32, f32)>);

fn sampling(c: &mut Cursor<'_>) -> Result<Sampling, BtfError> {
    let nv = c.u32("the view count")? as u64;
    // Each view takes at least 12 bytes (θ, φ, light count).
    c.need(nv.checked_mul(12), "the view directions")?;
    if nv == 0 {
        return Err(c.err("0 view directions".into()));
    }
    let mut views = Vec::new();
    let mut lights: Vec<(f32, f32)> = Vec::new();
    for v in 0..nv {
        views.push(direction(c, &format!("view {v}"))?);
        let nl = c.u32(&format!("view {v}: light count"))? as u64;
        c.need(nl.checked_mul(8), &format!("view {v}: light directions"))?;
        if v == 0 {
            if nl == 0 {
                return Err(c.err("0 light directions".into()));
            }
            for l in 0..nl {
                lights.push(direction(c, &format!("light {l}"))?);
            }
        } else if nl != lights.len() as u64 {
            return Err(c.err(format!(
                "view {v} has {nl} lights but view 0 has {}: every view must have the same light \
                 hemisphere (as btflib requires)",
                lights.len()
            )));
        } else {
            c.skip(nl * 8, &format!("view {v}: light directions"))?;
        }
    }
    Ok((views, lights))
}

/// The largest Bonn `.btf` file read (4 GiB; the UBO2014 DFMF files are a few hundred MB):
/// every size in its header is checked against the file's bytes, and the file against this.
pub const MAX_BTF_FILE_BYTES: u64 = 4 << 30;

/// Reads the file at `path` (a regular file of at most [`MAX_BTF_FILE_BYTES`]).
pub(crate) fn parse_file(path: &Path) -> Result<Parsed, BtfError> {
    let (f, len) = fileio::open_regular(path, "Bonn .btf file")?;
    if len > MAX_BTF_FILE_BYTES {
        return Err(fileio::InputError::TooLarge {
            path: path.to_path_buf(),
            what: "Bonn .btf file".into(),
            size: len,
            limit: MAX_BTF_FILE_BYTES,
        }
        .into());
    }
    // `take`: the length is what the header's sizes were checked against; a file that grows
    // while it is read cannot feed more than that.
    parse(
        std::io::BufReader::with_capacity(1 << 20, f.take(len)),
        len,
        path,
    )
}
