//! Reading and writing images: EXR (linear float RGB, exr crate) and PNG (8-bit sRGB, image
//! crate). Output goes through [`fileio::AtomicFile`]: a temporary file in the destination folder,
//! renamed over the destination once complete, so a crash or Ctrl-C never leaves a half-written
//! image.

use crate::error::{Result, TracerError};
use crate::film::Film;
use crate::part::PartInfo;
use crate::texture::linear_to_srgb;
use glam::Vec3;
use std::path::Path;

/// Output formats, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    /// OpenEXR, linear 32-bit float RGB.
    Exr,
    /// PNG, 8-bit sRGB.
    Png,
}

impl OutputFormat {
    /// The format of `path`'s extension (case-insensitive), or an error naming the choices.
    pub fn from_path(path: &Path) -> Result<OutputFormat> {
        match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
            Some("exr") => Ok(OutputFormat::Exr),
            Some("png") => Ok(OutputFormat::Png),
            _ => Err(TracerError::Output {
                path: path.to_path_buf(),
                message: "unknown output format: use a .exr (linear float) or .png (8-bit sRGB) file name".into(),
            }),
        }
    }
}

/// Checks before rendering that `path` can be written the way [`write_image`] will write it:
/// the format is known, and a temporary file of the name it will use can be created (and is
/// removed again) in the destination folder, which catches a name too long for the file
/// system, a missing or read-only folder.
pub fn check_writable(path: &Path) -> Result<()> {
    OutputFormat::from_path(path)?;
    if let Some(kind) = fileio::not_regular_kind(path) {
        return Err(TracerError::Output {
            path: path.to_path_buf(),
            message: format!(
                "is {kind}, not an image file; writing the image would replace it: choose another -o name"
            ),
        });
    }
    let too_long = path.file_name().is_some_and(|n| n.len() > 255);
    // A temporary like the one the write will use, created and removed again.
    match fileio::AtomicFile::new(path) {
        Ok(_) => Ok(()),
        Err(e) => Err(TracerError::Output {
            path: path.to_path_buf(),
            message: if too_long
                || e.kind() == std::io::ErrorKind::InvalidFilename
                || e.raw_os_error() == Some(36)
            {
                "the file name is too long for the file system (at most 255 bytes, and btf-trace \
                 writes through a temporary name about 20 bytes longer): choose a shorter -o name"
                    .into()
            } else {
                format!(
                    "cannot create a file in the output folder ({e}); choose a writable -o path"
                )
            },
        }),
    }
}

/// Writes `film` to `path` in the format its extension names, atomically.
pub fn write_image(film: &Film, path: &Path) -> Result<()> {
    write_image_part(film, path, None)
}

/// Writes `film` to `path` like [`write_image`]; an EXR file also records `info` in its header
/// and places the pixels at `info.crop` (the data window) of the full image (the display
/// window), as OpenEXR does for crops. PNG files carry no record.
pub fn write_image_part(film: &Film, path: &Path, info: Option<&PartInfo>) -> Result<()> {
    if let Some(i) = info
        && (i.crop.width(), i.crop.height()) != (film.width, film.height)
    {
        return Err(TracerError::Output {
            path: path.to_path_buf(),
            message: format!(
                "internal: a {}x{} film cannot be the crop {}",
                film.width, film.height, i.crop
            ),
        });
    }
    let format = OutputFormat::from_path(path)?;
    let io_err = |e: std::io::Error| TracerError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let tmp = fileio::AtomicFile::new(path).map_err(io_err)?;
    let result = match format {
        OutputFormat::Exr => write_exr_to(film, tmp.path(), info),
        OutputFormat::Png => write_png_to(film, tmp.path()),
    };
    // Dropped on an error, the temporary is removed.
    let result = result.and_then(|()| tmp.commit().map_err(io_err));
    result.map_err(|e| match e {
        TracerError::Output { message, .. } => TracerError::Output {
            path: path.to_path_buf(),
            message,
        },
        other => other,
    })
}

fn write_exr_to(film: &Film, tmp: &Path, info: Option<&PartInfo>) -> Result<()> {
    use exr::prelude::*;
    let w = film.width as usize;
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let p = film.pixels[y * w + x];
        (p.x, p.y, p.z)
    });
    // The default encoding leaves the tile order to the compressing threads, so the same image
    // gave byte-different files from run to run; in increasing order the file is a function of
    // the pixels (diffable, checksummable), for one sort of already compressed tiles.
    let encoding = Encoding {
        line_order: LineOrder::Increasing,
        ..Encoding::FAST_LOSSLESS
    };
    let size = (w, film.height as usize);
    let mut attributes = LayerAttributes::default();
    let mut display = IntegerBounds::from_dimensions(size);
    if let Some(i) = info {
        attributes.layer_position = Vec2(i.crop.x0 as i32, i.crop.y0 as i32);
        display = IntegerBounds::from_dimensions((i.full.0 as usize, i.full.1 as usize));
        attributes.other.insert(
            Text::from(PartInfo::ATTRIBUTE),
            AttributeValue::Text(Text::from_bytes_unchecked(i.to_text().into_bytes().into())),
        );
    }
    let layer = Layer::new(size, attributes, encoding, channels);
    Image::new(ImageAttributes::new(display), layer)
        .write()
        .to_file(tmp)
        .map_err(|e| TracerError::Output {
            path: tmp.to_path_buf(),
            message: format!("{e} (check that the folder exists and is writable)"),
        })
}

fn write_png_to(film: &Film, tmp: &Path) -> Result<()> {
    let mut img = image::RgbImage::new(film.width, film.height);
    for (i, px) in img.pixels_mut().enumerate() {
        let p = film.pixels[i];
        let enc = |c: f32| {
            let c = if c.is_finite() {
                c.clamp(0.0, 1.0)
            } else {
                0.0
            };
            (linear_to_srgb(c) * 255.0 + 0.5) as u8
        };
        *px = image::Rgb([enc(p.x), enc(p.y), enc(p.z)]);
    }
    img.save_with_format(tmp, image::ImageFormat::Png)
        .map_err(|e| TracerError::Output {
            path: tmp.to_path_buf(),
            message: format!("{e} (check that the folder exists and is writable)"),
        })
}

/// The largest EXR file read (environment maps, reference images), in bytes.
pub const MAX_EXR_FILE_BYTES: u64 = 4 << 30;

/// The most texels an EXR read here may have (16384 × 8192, a 16K lat-long map; 1.5 GiB as
/// float RGB): a header claiming more is refused before anything is allocated for it.
pub const MAX_EXR_TEXELS: u64 = 1 << 27;

/// Reads the first RGB(A) layer of an EXR file as linear RGB (row-major, row 0 at the top):
/// (width, height, texels). Regular files only, within [`MAX_EXR_FILE_BYTES`] and
/// [`MAX_EXR_TEXELS`].
pub fn read_exr_rgb(path: &Path) -> Result<(usize, usize, Vec<Vec3>)> {
    let bytes = fileio::read_limited(path, "EXR image", MAX_EXR_FILE_BYTES)?;
    read_exr_rgb_bytes(&bytes, path)
}

/// Checks an EXR file's headers before decoding: the first layer's size within
/// [`MAX_EXR_TEXELS`], and the declared chunks against the bytes given (every chunk takes at
/// least 16 bytes: an offset-table entry, a coordinate and a size), so a forged header cannot
/// make the decoder allocate what the file does not hold.
fn check_exr_header(bytes: &[u8], path: &Path) -> Result<()> {
    let err = |message: String| TracerError::Image {
        path: path.to_path_buf(),
        message,
    };
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
        .map_err(|e| {
            err(format!(
                "{e} (the file is damaged, truncated or not OpenEXR: give an OpenEXR file with R, G and B channels)"
            ))
        })?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| err("the file has no layer".into()))?;
    let (w, h) = (header.layer_size.0 as u64, header.layer_size.1 as u64);
    // Every layer, not only the first: the decoder picks the first one with RGB channels.
    for layer in &meta.headers {
        let (w, h) = (layer.layer_size.0 as u64, layer.layer_size.1 as u64);
        if w == 0 || h == 0 || w.saturating_mul(h) > MAX_EXR_TEXELS {
            return Err(err(format!(
                "the header declares {w}×{h} pixels; an EXR read here must have between 1 and \
                 {MAX_EXR_TEXELS} pixels (16384×8192): resample it"
            )));
        }
    }
    let min_bytes = fileio::exr_min_len(meta.headers.iter().map(|h| h.chunk_count as u64).sum());
    if (bytes.len() as u64) < min_bytes {
        return Err(err(format!(
            "the header declares {w}×{h} pixels in chunks that need at least {min_bytes} bytes, \
             but the file has {}; it is truncated or its header is damaged",
            bytes.len()
        )));
    }
    Ok(())
}

/// [`read_exr_rgb`] on the bytes of an EXR file; `path` names it in errors. The header's
/// declared size is checked against [`MAX_EXR_TEXELS`] and against the bytes given (every chunk
/// takes at least 16 bytes: an offset-table entry, a coordinate and a size) before decoding.
pub fn read_exr_rgb_bytes(bytes: &[u8], path: &Path) -> Result<(usize, usize, Vec<Vec3>)> {
    use exr::prelude::*;
    let err = |message: String| TracerError::Image {
        path: path.to_path_buf(),
        message,
    };
    check_exr_header(bytes, path)?;
    let img = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |res, _| {
                (
                    res.width(),
                    res.height(),
                    vec![Vec3::ZERO; res.width() * res.height()],
                )
            },
            |(w, _, px): &mut (usize, usize, Vec<Vec3>),
             pos: Vec2<usize>,
             (r, g, b, _a): (f32, f32, f32, f32)| {
                px[pos.y() * *w + pos.x()] = Vec3::new(r, g, b)
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| {
            err(format!(
                "{e} (give an OpenEXR file with R, G and B channels)"
            ))
        })?;
    let (w, h, px) = img.layer_data.channel_data.pixels;
    Ok((w, h, px))
}

/// An EXR file's pixels with the record [`write_image_part`] stored: the film holds the data
/// window (the crop). Truncated or damaged files, and EXR files without a record, are errors.
pub fn read_exr_part(path: &Path) -> Result<(PartInfo, Film)> {
    use exr::prelude::*;
    let bad = |message: String| TracerError::Image {
        path: path.to_path_buf(),
        message,
    };
    let bytes = fileio::read_limited(path, "EXR part", MAX_EXR_FILE_BYTES)?;
    check_exr_header(&bytes, path)?;
    let img = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |res, _| {
                let (w, h) = (res.width(), res.height());
                (w, Film::new(w as u32, h as u32))
            },
            |(w, film), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                film.pixels[pos.y() * *w + pos.x()] = Vec3::new(r, g, b)
            },
        )
        .first_valid_layer()
        .all_attributes()
        .pedantic()
        .from_buffered(std::io::Cursor::new(&bytes))
        .map_err(|e| {
            bad(format!(
                "{e} (the file is damaged or truncated: render the part again)"
            ))
        })?;
    let layer = &img.layer_data;
    let record = layer
        .attributes
        .other
        .get(&Text::from(PartInfo::ATTRIBUTE))
        .ok_or_else(|| {
            bad(format!(
                "no {} record in the header: not a part written by btf-trace (render parts with --crop or --tile to an .exr file)",
                PartInfo::ATTRIBUTE
            ))
        })?;
    let AttributeValue::Text(text) = record else {
        return Err(bad(format!(
            "the {} attribute is not text",
            PartInfo::ATTRIBUTE
        )));
    };
    let text = String::from_utf8_lossy(text.bytes());
    let info = PartInfo::from_text(&text).map_err(|e| bad(e.to_string()))?;
    let pos = layer.attributes.layer_position;
    let (w, h) = (layer.size.width(), layer.size.height());
    let display = img.attributes.display_window;
    if (pos.x(), pos.y()) != (info.crop.x0 as i32, info.crop.y0 as i32)
        || (w, h) != (info.crop.width() as usize, info.crop.height() as usize)
        || (display.position.x(), display.position.y()) != (0, 0)
        || (display.size.width(), display.size.height())
            != (info.full.0 as usize, info.full.1 as usize)
    {
        return Err(bad(format!(
            "the data window ({},{} size {w}x{h}) or display window disagrees with the record (crop {}, full {}x{})",
            pos.x(),
            pos.y(),
            info.crop,
            info.full.0,
            info.full.1
        )));
    }
    let film = layer.channel_data.pixels.1.clone();
    Ok((info, film))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same pixels give the same EXR bytes, however the compression threads finish: an image
    /// of many tiles with random content, written 8 times, with its pixels read back exactly.
    #[test]
    fn exr_files_are_a_function_of_the_pixels() {
        let dir = tempfile::tempdir().unwrap();
        let mut film = Film::new(700, 300);
        let mut rng = crate::sampler::Sampler::new(17, 0, 0);
        for p in film.pixels.iter_mut() {
            *p = Vec3::new(rng.next_f32(), rng.next_f32() * 4.0, rng.next_f32() * 0.1);
        }
        let first = dir.path().join("0.exr");
        write_image(&film, &first).unwrap();
        let want = std::fs::read(&first).unwrap();
        for k in 1..8 {
            let path = dir.path().join(format!("{k}.exr"));
            write_image(&film, &path).unwrap();
            assert!(std::fs::read(&path).unwrap() == want, "write {k} differs");
        }
        assert_eq!(read_exr_rgb(&first).unwrap().2, film.pixels);
    }

    /// A part keeps its record, its place in the full image and its pixels; a truncated copy and
    /// a plain EXR without a record are refused by name.
    #[test]
    fn parts_round_trip_and_damage_is_refused() {
        use crate::part::{Crop, PartInfo};
        let dir = tempfile::tempdir().unwrap();
        let crop = Crop::parse("3,5,40,9").unwrap();
        let mut film = Film::new(crop.width(), crop.height());
        let mut rng = crate::sampler::Sampler::new(3, 0, 0);
        for p in film.pixels.iter_mut() {
            *p = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
        }
        let info = PartInfo {
            scene_hash: "ab".repeat(32),
            settings: "spp=3 café".into(),
            frame: Some(12),
            full: (41, 10),
            crop,
            complete: true,
        };
        let path = dir.path().join("p.exr");
        write_image_part(&film, &path, Some(&info)).unwrap();
        let (back, px) = read_exr_part(&path).unwrap();
        assert_eq!(back, info);
        assert_eq!(px, film);
        let bytes = std::fs::read(&path).unwrap();
        for cut in [bytes.len() - 1, bytes.len() / 2, 40] {
            let t = dir.path().join(format!("t{cut}.exr"));
            std::fs::write(&t, &bytes[..cut]).unwrap();
            let err = read_exr_part(&t).unwrap_err().to_string();
            assert!(err.contains(&format!("t{cut}.exr")), "{err}");
        }
        let plain = dir.path().join("plain.exr");
        write_image(&film, &plain).unwrap();
        assert!(
            read_exr_part(&plain)
                .unwrap_err()
                .to_string()
                .contains("btfTrace")
        );
        let wrong = PartInfo {
            crop: Crop::full(41, 10),
            ..info
        };
        assert!(write_image_part(&film, &path, Some(&wrong)).is_err());
    }

    #[test]
    fn exr_round_trip_is_exact_and_png_is_srgb() {
        let dir = tempfile::tempdir().unwrap();
        let mut film = Film::new(3, 2);
        for (i, p) in film.pixels.iter_mut().enumerate() {
            *p = Vec3::new(i as f32 * 0.37, 1.0 / (i as f32 + 1.0), 12.5);
        }
        let exr_path = dir.path().join("a.exr");
        write_image(&film, &exr_path).unwrap();
        let (w, h, px) = read_exr_rgb(&exr_path).unwrap();
        assert_eq!((w, h), (3, 2));
        assert_eq!(px, film.pixels);

        let png_path = dir.path().join("a.png");
        let mut grey = Film::new(1, 1);
        grey.pixels[0] = Vec3::splat(crate::texture::srgb_to_linear(128.0 / 255.0));
        write_image(&grey, &png_path).unwrap();
        let back = image::open(&png_path).unwrap().to_rgb8();
        assert_eq!(back.get_pixel(0, 0).0, [128, 128, 128]);
        // No temporary files left behind.
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }

    #[test]
    fn unknown_extension_and_missing_folder_are_errors() {
        let film = Film::new(1, 1);
        assert!(matches!(
            write_image(&film, Path::new("x.bmp")),
            Err(TracerError::Output { .. })
        ));
        let err = write_image(&film, Path::new("/nonexistent-folder-xyz/a.exr")).unwrap_err();
        assert!(
            err.to_string().contains("/nonexistent-folder-xyz/a.exr"),
            "{err}"
        );
    }
}
