//! Images and texture references: every image decoded in parallel, samplers' wrap and filter
//! modes, and KHR_texture_transform.

use super::import::{self, InputFile};
use super::workarounds;
use crate::error::{Result, TracerError};
use crate::texture::{Image, TextureRef, TextureTransform, Wrap};
use glam::Vec2;
use rayon::prelude::*;
use std::path::Path;

/// Decodes every image of the document in parallel: the images and the files read, with their
/// sizes.
pub(super) fn load_images(
    doc: &gltf::Document,
    base: Option<&Path>,
    buffers: &[gltf::buffer::Data],
    path: &Path,
) -> Result<(Vec<Image>, Vec<InputFile>)> {
    let image_err = |message: String| TracerError::Image {
        path: path.to_path_buf(),
        message,
    };
    if let Some(message) = workarounds::image_source_error(doc) {
        return Err(image_err(message));
    }
    let sources: Vec<gltf::Image> = doc.images().collect();
    let loaded: Vec<(Image, Option<(std::path::PathBuf, u64)>)> = sources
        .par_iter()
        .map(|img| {
            if let Some(message) = workarounds::image_view_error(img, buffers) {
                return Err(image_err(message));
            }
            let (bytes, file) = import::image_bytes(img, base, buffers, path)?;
            let name = format!(
                "image {} ({})",
                img.index(),
                img.name().unwrap_or("unnamed")
            );
            let image = import::decode_texture(&bytes, &name, path)?;
            Ok((image, file.map(|f| (f, bytes.len() as u64))))
        })
        .collect::<Result<_>>()?;
    let mut files = Vec::new();
    let mut images = Vec::new();
    for (image, file) in loaded {
        images.push(image);
        files.extend(file);
    }
    Ok((images, files))
}

fn wrap(m: gltf::texture::WrappingMode) -> Wrap {
    match m {
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
    }
}

/// KHR_texture_transform from the raw extension JSON (the crate exposes it on `Info` but not on
/// normal textures), with the texCoord override it may carry.
fn texture_transform(ext: Option<&serde_json::Value>) -> (Option<TextureTransform>, Option<u32>) {
    let Some(v) = ext else { return (None, None) };
    let pair = |key: &str, default: Vec2| {
        v.get(key)
            .and_then(|a| a.as_array())
            .and_then(|a| {
                Some(Vec2::new(
                    a.first()?.as_f64()? as f32,
                    a.get(1)?.as_f64()? as f32,
                ))
            })
            .unwrap_or(default)
    };
    let t = TextureTransform {
        offset: pair("offset", Vec2::ZERO),
        rotation: v.get("rotation").and_then(|r| r.as_f64()).unwrap_or(0.0) as f32,
        scale: pair("scale", Vec2::ONE),
    };
    let tex_coord = v.get("texCoord").and_then(|t| t.as_u64()).map(|t| t as u32);
    (Some(t), tex_coord)
}

pub(super) fn texture_ref(
    texture: gltf::Texture,
    tex_coord: u32,
    ext: Option<&serde_json::Value>,
    srgb: bool,
) -> Option<TextureRef> {
    let sampler = texture.sampler();
    let (transform, tc) = texture_transform(ext);
    let image = texture.source().index() as u32;
    Some(TextureRef {
        image,
        wrap: [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
        tex_coord: tc.unwrap_or(tex_coord),
        transform,
        srgb,
        bilinear: !matches!(
            sampler.mag_filter(),
            Some(gltf::texture::MagFilter::Nearest)
        ),
    })
}

pub(super) fn info_ref(info: gltf::texture::Info, srgb: bool) -> Option<TextureRef> {
    let ext = info.extension_value("KHR_texture_transform").cloned();
    texture_ref(info.texture(), info.tex_coord(), ext.as_ref(), srgb)
}
