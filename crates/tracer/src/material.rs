//! Materials: what a surface point reflects and emits.
//!
//! [`Material`] is an enum so the hot path dispatches without virtual calls. [`Material::Btf`]
//! turns a [`SurfaceInteraction`] (UV, texture frame from dP/du, dP/dv or TANGENT, shading
//! normal) into a measured BTF evaluated in that frame.

use crate::bsdf::{Bsdf, BsdfModel, GltfBrdf, Lambert, VertexContext};
use crate::btf_material::BtfMaterial;
use crate::interaction::SurfaceInteraction;
use crate::texture::{Image, TextureRef};
use btf::Frame;
use glam::{Vec3, Vec4};
use std::sync::Arc;

/// glTF 2.0 metallic-roughness material.
#[derive(Clone, Debug)]
pub struct PbrMaterial {
    /// Linear base colour factor (RGBA).
    pub base_color: Vec4,
    /// Base colour texture (sRGB).
    pub base_color_texture: Option<TextureRef>,
    /// Metalness factor.
    pub metallic: f32,
    /// Perceptual roughness factor.
    pub roughness: f32,
    /// Metallic (blue) and roughness (green) texture, linear.
    pub metallic_roughness_texture: Option<TextureRef>,
    /// Tangent-space normal map, linear, with its `scale`.
    pub normal_texture: Option<(TextureRef, f32)>,
    /// Emissive factor times KHR_materials_emissive_strength (linear radiance, W/(m²·sr)).
    pub emissive: Vec3,
    /// Emissive texture (sRGB), multiplied with `emissive`.
    pub emissive_texture: Option<TextureRef>,
    /// KHR_materials_specular `specularFactor` (1 without the extension).
    pub specular: f32,
    /// KHR_materials_specular `specularColorFactor` (linear; 1 without the extension).
    pub specular_color: Vec3,
}

impl Default for PbrMaterial {
    /// The glTF default material: white, metallic 1, roughness 1 (the specification's defaults).
    fn default() -> Self {
        PbrMaterial {
            base_color: Vec4::ONE,
            base_color_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            normal_texture: None,
            emissive: Vec3::ZERO,
            emissive_texture: None,
            specular: 1.0,
            specular_color: Vec3::ONE,
        }
    }
}

impl PbrMaterial {
    /// A plain diffuse (metallic 0, roughness 1) material of the given linear colour.
    pub fn diffuse(color: Vec3) -> PbrMaterial {
        PbrMaterial {
            base_color: color.extend(1.0),
            metallic: 0.0,
            ..PbrMaterial::default()
        }
    }
}

/// The reflectance model of a material slot.
#[derive(Clone, Debug)]
pub enum Material {
    /// glTF metallic-roughness.
    Pbr(PbrMaterial),
    /// Ideal Lambertian reflector with a constant albedo and optional emission (test scenes,
    /// comparison with other renderers).
    Lambert {
        /// Hemispherical reflectance.
        albedo: Vec3,
        /// Emitted radiance.
        emission: Vec3,
    },
    /// A measured BTF (emits nothing).
    Btf(Arc<BtfMaterial>),
}

/// A material as the scene holds it: the model plus glTF's per-material flags.
#[derive(Clone, Debug)]
pub struct MaterialSlot {
    /// glTF material name (what `--btf NAME=DIR` matches).
    pub name: Option<String>,
    /// glTF `doubleSided`: emission leaves both faces.
    pub double_sided: bool,
    /// The model.
    pub material: Material,
}

impl MaterialSlot {
    /// Emitted radiance at the interaction toward `si.wo` (front faces only unless double-sided).
    #[inline]
    pub fn emission(&self, si: &SurfaceInteraction, images: &[Image]) -> Vec3 {
        if si.back_face && !self.double_sided {
            return Vec3::ZERO;
        }
        self.material.emission(si, images)
    }

    /// The upper bound of emitted radiance used to weight light sampling (texture mean included).
    pub fn emission_scale(&self, images: &[Image]) -> Vec3 {
        match &self.material {
            Material::Pbr(m) => {
                let t = m
                    .emissive_texture
                    .and_then(|t| images.get(t.image as usize).map(|img| img.mean_rgb(t.srgb)))
                    .unwrap_or(Vec3::ONE);
                m.emissive * t
            }
            Material::Lambert { emission, .. } => *emission,
            Material::Btf(_) => Vec3::ZERO,
        }
    }
}

impl Material {
    /// Emitted radiance at the interaction (ignoring sidedness).
    #[inline]
    pub fn emission(&self, si: &SurfaceInteraction, images: &[Image]) -> Vec3 {
        // Most surfaces emit nothing: answer that here, in the caller, before passing the UVs to
        // the full lookup (which starts with the same test, so the value is the same).
        if let Material::Pbr(m) = self
            && m.emissive == Vec3::ZERO
        {
            return Vec3::ZERO;
        }
        self.emission_at(&si.uv, images)
    }

    /// Emitted radiance at a point with the given UV sets (ignoring sidedness).
    pub fn emission_at(&self, uv: &[glam::Vec2; 2], images: &[Image]) -> Vec3 {
        match self {
            Material::Pbr(m) => {
                if m.emissive == Vec3::ZERO {
                    return Vec3::ZERO;
                }
                let t = m
                    .emissive_texture
                    .map(|t| t.sample(images, uv).truncate())
                    .unwrap_or(Vec3::ONE);
                m.emissive * t
            }
            Material::Lambert { emission, .. } => *emission,
            Material::Btf(_) => Vec3::ZERO,
        }
    }

    /// The BSDF at the interaction: textures looked up, normal map applied to the shading frame;
    /// `ctx` tells it about the path vertex (depth, random bits) for models that care.
    #[inline]
    pub fn bsdf(
        &self,
        si: &SurfaceInteraction,
        images: &[Image],
        ctx: &mut VertexContext<'_>,
    ) -> Bsdf<'_> {
        // A dielectric without a specular lobe and without textures is Lambertian with its base
        // colour (`bsdf_general` would build the whole glTF BRDF and then pick the same Lambert
        // from it: the same albedo, frame and normal, bit for bit), and so is `Lambert`: both
        // are built here, in the caller, without a call.
        match self {
            Material::Pbr(m)
                if m.base_color_texture.is_none()
                    && m.metallic_roughness_texture.is_none()
                    && m.normal_texture.is_none()
                    && m.metallic.clamp(0.0, 1.0) == 0.0
                    && m.specular.clamp(0.0, 1.0) == 0.0 =>
            {
                return Bsdf {
                    frame: si.frame,
                    ng: si.ng,
                    model: BsdfModel::Lambert(Lambert {
                        albedo: m.base_color.truncate().max(Vec3::ZERO),
                    }),
                };
            }
            Material::Lambert { albedo, .. } => {
                return Bsdf {
                    frame: si.frame,
                    ng: si.ng,
                    model: BsdfModel::Lambert(Lambert { albedo: *albedo }),
                };
            }
            _ => {}
        }
        self.bsdf_general(si, images, ctx)
    }

    /// [`Material::bsdf`] for every material (out of line: textures, normal maps, BTFs).
    fn bsdf_general(
        &self,
        si: &SurfaceInteraction,
        images: &[Image],
        ctx: &mut VertexContext<'_>,
    ) -> Bsdf<'_> {
        match self {
            Material::Pbr(m) => {
                let mut base = m.base_color;
                if let Some(t) = &m.base_color_texture {
                    base *= t.sample(images, &si.uv);
                }
                let (mut metallic, mut roughness) = (m.metallic, m.roughness);
                if let Some(t) = &m.metallic_roughness_texture {
                    let s = t.sample(images, &si.uv);
                    roughness *= s.y;
                    metallic *= s.z;
                }
                let frame = match &m.normal_texture {
                    Some((t, scale)) => {
                        perturb_frame(si, t.sample(images, &si.uv).truncate(), *scale)
                    }
                    None => si.frame,
                };
                let brdf = GltfBrdf::new(base.truncate(), metallic, roughness)
                    .with_specular(m.specular, m.specular_color);
                // A dielectric without a specular lobe (KHR_materials_specular 0) is exactly
                // Lambertian: the same values and samples for a fraction of the work (no GGX
                // terms, half vector or Fresnel per evaluation).
                let model = if brdf.metallic == 0.0 && brdf.specular == 0.0 {
                    BsdfModel::Lambert(Lambert {
                        albedo: brdf.base_color,
                    })
                } else {
                    BsdfModel::Gltf(brdf)
                };
                Bsdf {
                    frame,
                    ng: si.ng,
                    model,
                }
            }
            Material::Lambert { albedo, .. } => Bsdf {
                frame: si.frame,
                ng: si.ng,
                model: BsdfModel::Lambert(Lambert { albedo: *albedo }),
            },
            Material::Btf(m) => Bsdf {
                frame: si.frame,
                ng: si.ng,
                model: BsdfModel::Btf(m.at_vertex(si.uv[0], si.frame.to_local(si.wo), ctx)),
            },
        }
    }
}

/// Applies a tangent-space normal-map texel (RGB in [0, 1]) to the interaction's frame.
///
/// glTF normal maps are in the frame (T, B_gltf, N) where B_gltf = (N × T)·w points toward
/// *decreasing* v; our texture frame's second axis t_v points toward increasing v (DESIGN.md §2), so
/// B_gltf = −t_v.
fn perturb_frame(si: &SurfaceInteraction, texel: Vec3, scale: f32) -> Frame {
    let f = si.frame;
    let c = texel * 2.0 - Vec3::ONE;
    let local = Vec3::new(c.x * scale, c.y * scale, c.z);
    let n = (f.t_u * local.x - f.t_v * local.y + f.n * local.z)
        .try_normalize()
        .unwrap_or(f.n);
    // Keep the perturbed normal on the viewer's side of the surface.
    let n = if n.dot(si.ng) <= 0.0 { f.n } else { n };
    Frame::from_tangents(n, f.t_u, f.t_v).unwrap_or_else(|| Frame::from_normal(n))
}
