//! Reading and writing slice images: JPEG and 8/16-bit PNG through `image`, EXR through `exr`.

use crate::BtfError;
use crate::slice::{Encoding, SampleKind, Slice, SliceData};
use image::ImageDecoder;
use std::path::Path;

/// The file formats a slice can be stored in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// JPEG (8-bit).
    Jpeg,
    /// PNG (8- or 16-bit).
    Png,
    /// OpenEXR (float, linear).
    Exr,
}

impl FileKind {
    /// The kind for a file extension (case-insensitive), if it is a slice image.
    pub fn from_path(p: &Path) -> Option<FileKind> {
        let e = p.extension()?.to_str()?.to_ascii_lowercase();
        match e.as_str() {
            "jpg" | "jpeg" => Some(FileKind::Jpeg),
            "png" => Some(FileKind::Png),
            "exr" => Some(FileKind::Exr),
            _ => None,
        }
    }
}

fn decode_err(p: &Path, e: impl std::fmt::Display) -> BtfError {
    BtfError::Decode {
        path: p.to_path_buf(),
        message: e.to_string(),
    }
}

/// Reads only the header: (width, height, stored sample kind).
pub fn probe(p: &Path) -> Result<(u32, u32, SampleKind), BtfError> {
    match FileKind::from_path(p) {
        Some(FileKind::Exr) => {
            let meta =
                exr::meta::MetaData::read_from_file(p, false).map_err(|e| decode_err(p, e))?;
            let h = meta
                .headers
                .first()
                .ok_or_else(|| decode_err(p, "no layer"))?;
            Ok((
                h.layer_size.0 as u32,
                h.layer_size.1 as u32,
                SampleKind::F32,
            ))
        }
        _ => {
            let r = image::ImageReader::open(p)
                .map_err(|e| BtfError::io(p, &e))?
                .with_guessed_format()
                .map_err(|e| BtfError::io(p, &e))?;
            let d = r.into_decoder().map_err(|e| decode_err(p, e))?;
            let (w, h) = d.dimensions();
            let kind = match d.color_type().bytes_per_pixel() / d.color_type().channel_count() {
                1 => SampleKind::U8,
                2 => SampleKind::U16,
                _ => SampleKind::F32,
            };
            Ok((w, h, kind))
        }
    }
}

/// Refuses float slices holding NaN, infinite or negative values rather than altering them:
/// such values mean a broken HDR merge, and silently clamping them would change the measurement.
fn check_radiance(p: &Path, values: &[f32]) -> Result<(), BtfError> {
    let non_finite = values.iter().filter(|v| !v.is_finite()).count();
    let negative = values.iter().filter(|v| **v < 0.0).count();
    if non_finite + negative == 0 {
        return Ok(());
    }
    Err(decode_err(
        p,
        format!(
            "{non_finite} of {} values are NaN or infinite and {negative} are negative; a BTF slice must hold \
             finite, non-negative radiance: fix the HDR merge or clamp the slice (btf-trace does not alter measurements)",
            values.len()
        ),
    ))
}

/// Decodes an image file into a slice stored as `kind` (converting when the file differs).
pub fn decode(p: &Path, kind: SampleKind, encoding: Encoding) -> Result<Slice, BtfError> {
    let (w, h, data) = match FileKind::from_path(p) {
        Some(FileKind::Exr) => {
            use exr::prelude::*;
            let img = read_first_rgba_layer_from_file(
                p,
                |res, _| (res.width(), vec![0f32; res.width() * res.height() * 3]),
                |(w, px): &mut (usize, Vec<f32>),
                 pos: Vec2<usize>,
                 (r, g, b, _a): (f32, f32, f32, f32)| {
                    let i = (pos.y() * *w + pos.x()) * 3;
                    px[i] = r;
                    px[i + 1] = g;
                    px[i + 2] = b;
                },
            )
            .map_err(|e| decode_err(p, e))?;
            let size = img.layer_data.size;
            let (_, px) = img.layer_data.channel_data.pixels;
            check_radiance(p, &px)?;
            (size.0 as u32, size.1 as u32, SliceData::F32(px))
        }
        _ => {
            let r = image::ImageReader::open(p)
                .map_err(|e| BtfError::io(p, &e))?
                .with_guessed_format()
                .map_err(|e| BtfError::io(p, &e))?;
            let img = r.decode().map_err(|e| decode_err(p, e))?;
            let (w, h) = (img.width(), img.height());
            let bpc = img.color().bytes_per_pixel() / img.color().channel_count();
            let data = match bpc {
                1 => SliceData::U8(img.into_rgb8().into_raw()),
                2 => SliceData::U16(img.into_rgb16().into_raw()),
                _ => SliceData::F32(img.into_rgb32f().into_raw()),
            };
            (w, h, data)
        }
    };
    let data = convert(data, kind, encoding);
    Slice::new(w, h, data, encoding)
}

/// Converts stored data to another sample kind; integer → float applies the encoding.
fn convert(data: SliceData, kind: SampleKind, enc: Encoding) -> SliceData {
    match (data, kind) {
        (d @ SliceData::U8(_), SampleKind::U8)
        | (d @ SliceData::U16(_), SampleKind::U16)
        | (d @ SliceData::F32(_), SampleKind::F32) => d,
        (SliceData::U8(v), SampleKind::U16) => {
            SliceData::U16(v.into_iter().map(|x| x as u16 * 257).collect())
        }
        (SliceData::U8(v), SampleKind::F32) => SliceData::F32(
            v.into_iter()
                .map(|x| enc.to_linear(x as f32 / 255.0))
                .collect(),
        ),
        (SliceData::U16(v), SampleKind::F32) => SliceData::F32(
            v.into_iter()
                .map(|x| enc.to_linear(x as f32 / 65535.0))
                .collect(),
        ),
        (SliceData::U16(v), SampleKind::U8) => SliceData::U8(
            v.into_iter()
                .map(|x| ((x as u32 + 128) / 257) as u8)
                .collect(),
        ),
        (SliceData::F32(v), SampleKind::U8) => SliceData::U8(
            v.into_iter()
                .map(|x| (enc.from_linear(x) * 255.0 + 0.5) as u8)
                .collect(),
        ),
        (SliceData::F32(v), SampleKind::U16) => SliceData::U16(
            v.into_iter()
                .map(|x| (enc.from_linear(x) * 65535.0 + 0.5) as u16)
                .collect(),
        ),
    }
}

/// Writes linear RGB (row-major, 3 floats per texel) as JPEG/PNG (8-bit, encoded with `enc`) or EXR.
pub fn write(
    p: &Path,
    w: u32,
    h: u32,
    rgb: &[f32],
    kind: FileKind,
    enc: Encoding,
) -> Result<u64, BtfError> {
    let tmp = p.with_extension(format!(
        "tmp.{}",
        p.extension().and_then(|e| e.to_str()).unwrap_or("img")
    ));
    match kind {
        FileKind::Exr => {
            exr::prelude::write_rgb_file(&tmp, w as usize, h as usize, |x, y| {
                let i = (y * w as usize + x) * 3;
                (rgb[i], rgb[i + 1], rgb[i + 2])
            })
            .map_err(|e| decode_err(p, e))?;
        }
        FileKind::Jpeg | FileKind::Png => {
            let bytes: Vec<u8> = rgb
                .iter()
                .map(|&v| (enc.from_linear(v) * 255.0 + 0.5) as u8)
                .collect();
            let img = image::RgbImage::from_raw(w, h, bytes)
                .ok_or_else(|| decode_err(p, "buffer size"))?;
            let f = std::fs::File::create(&tmp).map_err(|e| BtfError::io(&tmp, &e))?;
            let mut out = std::io::BufWriter::new(f);
            let r = if kind == FileKind::Jpeg {
                image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 95).encode_image(&img)
            } else {
                img.write_to(&mut out, image::ImageFormat::Png)
            };
            r.map_err(|e| decode_err(p, e))?;
            drop(out);
        }
    }
    std::fs::rename(&tmp, p).map_err(|e| BtfError::io(p, &e))?;
    Ok(std::fs::metadata(p).map(|m| m.len()).unwrap_or(0))
}
