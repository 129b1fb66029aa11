//! Materials: glTF metallic-roughness (with KHR_materials_emissive_strength and the
//! KHR_materials_specular factors) and the BTF settings a material or scene gives in its `extras`.

use super::textures::{info_ref, texture_ref};
use crate::btf_params::BtfParams;
use crate::error::{Result, TracerError};
use crate::material::{Material, MaterialSlot, PbrMaterial};
use glam::{Vec3, Vec4};
use std::path::Path;

/// The BTF dataset a material names in its `extras` (`{"btf": "relative/dir"}`), if any, and its
/// BTF parameters there (`btf_tiles`, ...; DESIGN.md §9).
pub(super) fn btf_hint(m: &gltf::Material, path: &Path) -> Result<(Option<String>, BtfParams)> {
    let Some(raw) = m.extras() else {
        return Ok((None, BtfParams::default()));
    };
    let name = m.name().unwrap_or("unnamed");
    let err = |message: String| TracerError::Scene {
        path: path.to_path_buf(),
        message,
    };
    let value: serde_json::Value = serde_json::from_str(raw.get())
        .map_err(|e| err(format!("material {name}: unreadable extras: {e}")))?;
    let Some(map) = value.as_object() else {
        return Ok((None, BtfParams::default()));
    };
    let params = BtfParams::from_extras(map).map_err(|e| {
        err(format!(
            "material {name}: {e} (fix it in the material's extras; in Blender, the material's BTF panel)"
        ))
    })?;
    match map.get("btf") {
        None => Ok((None, params)),
        Some(serde_json::Value::String(s)) => Ok((Some(s.clone()), params)),
        Some(other) => Err(err(format!(
            "material {name}: extras.btf is {other}, expected a dataset path string such as \"btf/wood\""
        ))),
    }
}

/// The slice-cache budget a glTF scene's `extras` give the datasets whose materials set none
/// (`{"btf_cache": "512M"}`, DESIGN.md §9).
pub(super) fn scene_btf_cache(scene: &gltf::Scene, path: &Path) -> Result<Option<u64>> {
    let err = |message: String| TracerError::Scene {
        path: path.to_path_buf(),
        message,
    };
    let Some(raw) = scene.extras() else {
        return Ok(None);
    };
    let value: serde_json::Value = serde_json::from_str(raw.get())
        .map_err(|e| err(format!("scene extras are unreadable: {e}")))?;
    let Some(v) = value.get("btf_cache") else {
        return Ok(None);
    };
    let bytes = match v {
        serde_json::Value::String(s) => crate::btf_params::parse_bytes(s).ok(),
        serde_json::Value::Number(n) => n.as_u64(),
        _ => None,
    };
    match bytes {
        Some(b) if b > 0 => Ok(Some(b)),
        _ => Err(err(format!(
            "the scene's extras.btf_cache is {v}, expected a budget such as \"512M\" or 536870912"
        ))),
    }
}

pub(super) fn convert_material(m: gltf::Material) -> MaterialSlot {
    let pbr = m.pbr_metallic_roughness();
    let strength = m.emissive_strength().unwrap_or(1.0);
    let normal_texture = m.normal_texture().and_then(|n| {
        let ext = n.extension_value("KHR_texture_transform").cloned();
        texture_ref(n.texture(), n.tex_coord(), ext.as_ref(), false).map(|t| (t, n.scale()))
    });
    let material = PbrMaterial {
        base_color: Vec4::from_array(pbr.base_color_factor()),
        base_color_texture: pbr.base_color_texture().and_then(|i| info_ref(i, true)),
        metallic: pbr.metallic_factor(),
        roughness: pbr.roughness_factor(),
        metallic_roughness_texture: pbr
            .metallic_roughness_texture()
            .and_then(|i| info_ref(i, false)),
        normal_texture,
        emissive: Vec3::from_array(m.emissive_factor()) * strength,
        emissive_texture: m.emissive_texture().and_then(|i| info_ref(i, true)),
        specular: 1.0,
        specular_color: Vec3::ONE,
    };
    let mut material = material;
    // KHR_materials_specular factors (its textures are not supported), read from the raw JSON.
    if let Some(ext) = m.extension_value("KHR_materials_specular") {
        if let Some(f) = ext.get("specularFactor").and_then(|v| v.as_f64()) {
            material.specular = f as f32;
        }
        if let Some(c) = ext.get("specularColorFactor").and_then(|v| v.as_array()) {
            let c: Vec<f32> = c
                .iter()
                .filter_map(|x| x.as_f64())
                .map(|x| x as f32)
                .collect();
            if c.len() == 3 {
                material.specular_color = Vec3::new(c[0], c[1], c[2]);
            }
        }
    }
    MaterialSlot {
        name: m.name().map(str::to_string),
        double_sided: m.double_sided(),
        material: Material::Pbr(material),
    }
}
