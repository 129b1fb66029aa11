//! Reading and writing slice images: JPEG and 8/16-bit PNG through `image`, EXR through `exr`.

use crate::BtfError;
use crate::slice::{Encoding, SampleKind, Slice, SliceData};
use image::ImageDecoder;
use std::io::Write;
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

/// The largest slice image file read, in bytes: no BTF slice comes near it, and a file beyond it
/// is a wrong path (a disk image, a sparse file) rather than a slice.
pub const MAX_SLICE_FILE_BYTES: u64 = 1 << 30;

/// The most texels a slice may have (8192 × 8192; measured BTFs are 256² to 1024²): a header
/// claiming more is refused before anything is allocated for it.
pub const MAX_SLICE_TEXELS: u64 = 1 << 26;

/// What the decoders may allocate for one slice: an 8192² RGBA16 image is 512 MiB.
const MAX_DECODE_ALLOC: u64 = 1 << 30;

/// Checks a header's claimed size against the stated limit and against the bytes the file holds.
/// `min_bytes` is the fewest bytes any file of that size and format can have.
fn check_dims(p: &Path, w: u32, h: u32, file_len: u64, min_bytes: u64) -> Result<(), BtfError> {
    if w == 0 || h == 0 {
        return Err(decode_err(
            p,
            format!("the header declares an empty {w}×{h} image"),
        ));
    }
    let texels = w as u64 * h as u64;
    if texels > MAX_SLICE_TEXELS {
        return Err(decode_err(
            p,
            format!(
                "the header declares {w}×{h} texels, more than the {MAX_SLICE_TEXELS}-texel limit \
                 for a BTF slice (8192×8192); resample the slice or check the file"
            ),
        ));
    }
    if file_len < min_bytes {
        return Err(decode_err(
            p,
            format!(
                "the header declares {w}×{h} texels, which no file of {file_len} bytes can hold \
                 (at least {min_bytes} bytes); the file is truncated or its header is damaged"
            ),
        ));
    }
    Ok(())
}

fn png_min_bytes(w: u32, h: u32) -> u64 {
    fileio::png_min_len(w, h)
}

fn exr_min_bytes(meta: &exr::meta::MetaData) -> u64 {
    fileio::exr_min_len(meta.headers.iter().map(|h| h.chunk_count as u64).sum())
}

/// Reads a slice file within [`MAX_SLICE_FILE_BYTES`] (regular files only).
fn read_slice_file(p: &Path) -> Result<Vec<u8>, BtfError> {
    Ok(fileio::read_limited(
        p,
        "slice image",
        MAX_SLICE_FILE_BYTES,
    )?)
}

fn exr_meta(p: &Path, r: impl std::io::Read, len: u64) -> Result<(u32, u32), BtfError> {
    let meta = exr::meta::MetaData::read_from_buffered(r, false).map_err(|e| decode_err(p, e))?;
    let h = meta
        .headers
        .first()
        .ok_or_else(|| decode_err(p, "no layer"))?;
    let (w, ht) = (h.layer_size.0, h.layer_size.1);
    let (w, ht) = (
        u32::try_from(w).unwrap_or(u32::MAX),
        u32::try_from(ht).unwrap_or(u32::MAX),
    );
    check_dims(p, w, ht, len, exr_min_bytes(&meta))?;
    Ok((w, ht))
}

fn image_reader<R: std::io::BufRead + std::io::Seek>(
    p: &Path,
    r: R,
) -> Result<image::ImageReader<R>, BtfError> {
    let mut r = image::ImageReader::new(r)
        .with_guessed_format()
        .map_err(|e| BtfError::io(p, &e))?;
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_DECODE_ALLOC);
    r.limits(limits);
    Ok(r)
}

fn image_dims(p: &Path, d: &impl ImageDecoder, is_png: bool, len: u64) -> Result<(), BtfError> {
    let (w, h) = d.dimensions();
    let min = if is_png { png_min_bytes(w, h) } else { 0 };
    check_dims(p, w, h, len, min)
}

/// Reads only the header: (width, height, stored sample kind). The size the header declares is
/// checked against [`MAX_SLICE_TEXELS`] and against the file's length.
pub fn probe(p: &Path) -> Result<(u32, u32, SampleKind), BtfError> {
    let (file, len) = fileio::open_regular(p, "slice image")?;
    if len > MAX_SLICE_FILE_BYTES {
        return Err(fileio::InputError::TooLarge {
            path: p.to_path_buf(),
            what: "slice image".into(),
            size: len,
            limit: MAX_SLICE_FILE_BYTES,
        }
        .into());
    }
    let buffered = std::io::BufReader::new(file);
    match FileKind::from_path(p) {
        Some(FileKind::Exr) => {
            let (w, h) = exr_meta(p, buffered, len)?;
            Ok((w, h, SampleKind::F32))
        }
        _ => {
            let r = image_reader(p, buffered)?;
            let is_png = r.format() == Some(image::ImageFormat::Png);
            let d = r.into_decoder().map_err(|e| decode_err(p, e))?;
            image_dims(p, &d, is_png, len)?;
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
    let bytes = read_slice_file(p)?;
    decode_bytes(&bytes, p, kind, encoding)
}

/// [`decode`] on the bytes of a slice file; `p` names it in errors and its extension chooses
/// the decoder (EXR, else PNG/JPEG by content).
pub fn decode_bytes(
    bytes: &[u8],
    p: &Path,
    kind: SampleKind,
    encoding: Encoding,
) -> Result<Slice, BtfError> {
    let len = bytes.len() as u64;
    let (w, h, data) = match FileKind::from_path(p) {
        Some(FileKind::Exr) => {
            use exr::prelude::*;
            exr_meta(p, std::io::Cursor::new(bytes), len)?;
            let img = read()
                .no_deep_data()
                .largest_resolution_level()
                .rgba_channels(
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
                .first_valid_layer()
                .all_attributes()
                .from_buffered(std::io::Cursor::new(bytes))
                .map_err(|e| decode_err(p, e))?;
            let size = img.layer_data.size;
            let (_, px) = img.layer_data.channel_data.pixels;
            check_radiance(p, &px)?;
            (size.0 as u32, size.1 as u32, SliceData::F32(px))
        }
        _ => {
            let r = image_reader(p, std::io::Cursor::new(bytes))?;
            let is_png = r.format() == Some(image::ImageFormat::Png);
            let d = r.into_decoder().map_err(|e| decode_err(p, e))?;
            image_dims(p, &d, is_png, len)?;
            let img = image::DynamicImage::from_decoder(d).map_err(|e| decode_err(p, e))?;
            let (w, h) = (img.width(), img.height());
            let bpc = img.color().bytes_per_pixel() / img.color().channel_count();
            let data = match bpc {
                1 => SliceData::U8(img.into_rgb8().into_raw()),
                2 => SliceData::U16(img.into_rgb16().into_raw()),
                _ => {
                    let v = img.into_rgb32f().into_raw();
                    check_radiance(p, &v)?;
                    SliceData::F32(v)
                }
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
    let mut tmp = fileio::AtomicFile::new(p).map_err(|e| BtfError::io(p, &e))?;
    match kind {
        FileKind::Exr => {
            exr::prelude::write_rgb_file(tmp.path(), w as usize, h as usize, |x, y| {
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
            let mut out = std::io::BufWriter::new(tmp.file());
            let r = if kind == FileKind::Jpeg {
                image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 95).encode_image(&img)
            } else {
                img.write_to(&mut out, image::ImageFormat::Png)
            };
            r.map_err(|e| decode_err(p, e))?;
            out.flush().map_err(|e| BtfError::io(p, &e))?;
        }
    }
    // A dataset is thousands of slices, completed by its manifest: one flush per slice would cost
    // more than the encoding.
    tmp.commit_unsynced().map_err(|e| BtfError::io(p, &e))?;
    Ok(std::fs::metadata(p).map(|m| m.len()).unwrap_or(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every real PNG is at least as long as the bound says: the bound is a floor, never a guess.
    #[test]
    fn png_bound_never_exceeds_a_real_file() {
        for (w, h) in [(1u32, 1u32), (16, 16), (300, 7), (1024, 1024)] {
            let img = image::GrayImage::new(w, h); // all zeros: compresses best
            let mut v = Vec::new();
            img.write_to(&mut std::io::Cursor::new(&mut v), image::ImageFormat::Png)
                .unwrap();
            assert!(
                png_min_bytes(w, h) <= v.len() as u64,
                "{w}x{h}: {}",
                v.len()
            );
        }
        assert!(png_min_bytes(60000, 60000) > 400_000);
    }

    #[test]
    fn header_sizes_beyond_the_limit_or_the_file_are_refused() {
        let p = Path::new("s.png");
        assert!(check_dims(p, 256, 256, 1000, png_min_bytes(256, 256)).is_ok());
        let e = check_dims(p, 60000, 60000, 1700, 0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.png") && e.contains("60000×60000") && e.contains("limit"),
            "{e}"
        );
        let e = check_dims(p, 8000, 8000, 70, png_min_bytes(8000, 8000))
            .unwrap_err()
            .to_string();
        assert!(e.contains("truncated"), "{e}");
        assert!(check_dims(p, 0, 5, 100, 0).is_err());
    }
}
