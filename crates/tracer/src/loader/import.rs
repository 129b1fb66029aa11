//! Bounded reading of what a glTF file refers to: buffers and texture images.
//!
//! The gltf crate's importer reads an external buffer file whole whatever `byteLength` says (a
//! 2 GB sparse `.bin` behind a 144-byte buffer was read in full), follows any path into FIFOs and
//! devices, and decodes images without naming them. Here every external file goes through
//! [`fileio`]: regular files only, a buffer reads exactly its `byteLength` bytes (the file may be
//! longer, never shorter), a texture file is bounded, and a texture's declared size is checked
//! against [`MAX_TEXTURE_TEXELS`] before it is decoded.

use crate::error::{Result, TracerError};
use crate::texture::{Image, Texels};
use std::path::{Path, PathBuf};

/// The largest buffer a glTF file may declare (`byteLength`), in bytes: GLB files cannot exceed
/// 4 GiB, and this renderer reads a buffer into memory whole.
pub const MAX_BUFFER_BYTES: u64 = 4 << 30;

/// The largest scene file (`.gltf` / `.glb`) read: a GLB's length field is 32-bit.
pub const MAX_SCENE_BYTES: u64 = 4 << 30;

/// The largest texture image file read, in bytes.
pub const MAX_TEXTURE_FILE_BYTES: u64 = 1 << 30;

/// The most texels a texture may have (8192 × 8192 = 256 MiB as 8-bit RGBA): a header claiming
/// more is refused before decoding.
pub const MAX_TEXTURE_TEXELS: u64 = 1 << 26;

/// The file an external (non-`data:`) URI names, relative to `base`; `None` for a `data:` URI.
pub fn external_file(uri: &str, base: &Path) -> Option<PathBuf> {
    if uri.starts_with("data:") {
        return None;
    }
    let decoded = |s: &str| {
        urlencoding::decode(s)
            .map(|c| c.into_owned())
            .unwrap_or_else(|_| s.to_string())
    };
    if let Some(rest) = uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))
    {
        return Some(PathBuf::from(decoded(rest)));
    }
    Some(base.join(decoded(uri)))
}

/// A file read while loading a scene, with the bytes read from it.
pub type InputFile = (PathBuf, u64);

/// Loads every buffer of `doc`: the GLB binary chunk, `data:` URIs (bounded by the scene file
/// they sit in), or external files read to exactly `byteLength` bytes. `base` is `None` for
/// in-memory loading, where external files are refused. Returns the buffers and the external
/// files read, with the bytes read from each.
pub fn import_buffers(
    doc: &gltf::Document,
    base: Option<&Path>,
    mut blob: Option<Vec<u8>>,
    path: &Path,
) -> Result<(Vec<gltf::buffer::Data>, Vec<InputFile>)> {
    let gltf_err = |message: String| TracerError::Gltf {
        path: path.to_path_buf(),
        message,
    };
    let mut out = Vec::new();
    let mut external = Vec::new();
    for buffer in doc.buffers() {
        let need = buffer.length() as u64;
        if need > MAX_BUFFER_BYTES {
            return Err(gltf_err(format!(
                "buffer {} declares a byteLength of {need} bytes, more than the {MAX_BUFFER_BYTES}-byte \
                 limit for one buffer; the file is corrupt or too large for btf-trace",
                buffer.index()
            )));
        }
        let mut data = match buffer.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                gltf_err(format!(
                    "buffer {} refers to the GLB binary chunk, but the file has none; re-export it",
                    buffer.index()
                ))
            })?,
            gltf::buffer::Source::Uri(uri) => match base.and_then(|b| external_file(uri, b)) {
                Some(file) => {
                    let what = format!("buffer {} of {}", buffer.index(), path.display());
                    let bytes = fileio::read_prefix(&file, &what, need, MAX_BUFFER_BYTES)?;
                    external.push((file, need));
                    bytes
                }
                None => {
                    if !uri.starts_with("data:") {
                        return Err(gltf_err(format!(
                            "buffer {} refers to the external file {uri}, which in-memory loading \
                             does not read; embed it (data URI or .glb)",
                            buffer.index()
                        )));
                    }
                    gltf::buffer::Data::from_source(buffer.source(), None)
                        .map_err(|e| {
                            gltf_err(format!(
                                "buffer {}: cannot decode its data URI: {e}",
                                buffer.index()
                            ))
                        })?
                        .0
                }
            },
        };
        if (data.len() as u64) < need {
            return Err(gltf_err(format!(
                "buffer {} declares {need} bytes but holds {}; the file is truncated: re-export it",
                buffer.index(),
                data.len()
            )));
        }
        // Accessors index at most byteLength bytes; a GLB chunk may be padded past it.
        data.truncate(need as usize);
        while data.len() % 4 != 0 {
            data.push(0);
        }
        out.push(gltf::buffer::Data(data));
    }
    Ok((out, external))
}

/// The encoded bytes of image `img`: an external file (bounded), a `data:` URI, or a buffer view
/// (already checked to lie inside its buffer). Returns the bytes and the file they came from.
pub fn image_bytes(
    img: &gltf::Image,
    base: Option<&Path>,
    buffers: &[gltf::buffer::Data],
    path: &Path,
) -> Result<(Vec<u8>, Option<PathBuf>)> {
    match img.source() {
        gltf::image::Source::View { view, .. } => {
            let data = buffers
                .get(view.buffer().index())
                .map_or(&[][..], |b| &b.0[..]);
            let range = view.offset()..view.offset().saturating_add(view.length());
            Ok((data.get(range).unwrap_or(&[]).to_vec(), None))
        }
        gltf::image::Source::Uri { uri, .. } => match base.and_then(|b| external_file(uri, b)) {
            Some(file) => {
                let what = format!("texture image {} of {}", img.index(), path.display());
                let bytes = fileio::read_limited(&file, &what, MAX_TEXTURE_FILE_BYTES)?;
                Ok((bytes, Some(file)))
            }
            None if uri.starts_with("data:") => {
                let data = gltf::buffer::Data::from_source(gltf::buffer::Source::Uri(uri), None)
                    .map_err(|e| TracerError::Image {
                        path: path.to_path_buf(),
                        message: format!("image {}: cannot decode its data URI: {e}", img.index()),
                    })?;
                Ok((data.0, None))
            }
            None => Err(TracerError::Image {
                path: path.to_path_buf(),
                message: format!(
                    "image {} refers to the external file {uri}, which in-memory loading does not read",
                    img.index()
                ),
            }),
        },
    }
}

/// Decodes a PNG or JPEG texture; `name` names it in errors. Its declared size is checked against
/// [`MAX_TEXTURE_TEXELS`] before any pixel is decoded.
pub fn decode_texture(bytes: &[u8], name: &str, path: &Path) -> Result<Image> {
    use image::ImageDecoder;
    let err = |message: String| TracerError::Image {
        path: path.to_path_buf(),
        message: format!("{name}: {message}"),
    };
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| err(e.to_string()))?;
    if !matches!(
        reader.format(),
        Some(image::ImageFormat::Png | image::ImageFormat::Jpeg)
    ) {
        return Err(err(
            "not a PNG or JPEG image (only PNG and JPEG textures are supported)".into(),
        ));
    }
    let is_png = reader.format() == Some(image::ImageFormat::Png);
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_TEXTURE_TEXELS * 8);
    reader.limits(limits);
    let decoder = reader.into_decoder().map_err(|e| err(e.to_string()))?;
    let (w, h) = decoder.dimensions();
    if w == 0 || h == 0 || w as u64 * h as u64 > MAX_TEXTURE_TEXELS {
        return Err(err(format!(
            "the image header declares {w}×{h} texels; a texture must have between 1 and \
             {MAX_TEXTURE_TEXELS} texels (8192×8192): resize it"
        )));
    }
    let floor = if is_png { fileio::png_min_len(w, h) } else { 0 };
    if (bytes.len() as u64) < floor {
        return Err(err(format!(
            "the image header declares {w}×{h} texels, which no PNG of {} bytes can hold (at least \
             {floor}); the file is truncated or its header is damaged",
            bytes.len()
        )));
    }
    let img = image::DynamicImage::from_decoder(decoder).map_err(|e| err(e.to_string()))?;
    let bpc = img.color().bytes_per_pixel() / img.color().channel_count().max(1);
    let texels = if bpc == 1 {
        Texels::Rgba8(img.into_rgba8().pixels().map(|p| p.0).collect())
    } else {
        Texels::RgbaF32(img.into_rgba32f().pixels().map(|p| p.0).collect())
    };
    Ok(Image {
        width: w,
        height: h,
        texels,
    })
}
