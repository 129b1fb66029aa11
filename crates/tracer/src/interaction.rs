//! The surface interaction: everything known about a ray's hit point that materials need.

use btf::Frame;
use glam::{Vec2, Vec3};

/// A ray–surface hit, resolved into shading quantities (world space).
#[derive(Clone, Copy, Debug)]
pub struct SurfaceInteraction {
    /// Hit point.
    pub p: Vec3,
    /// Distance along the ray.
    pub t: f32,
    /// Direction toward the viewer (−ray direction).
    pub wo: Vec3,
    /// Unit geometric normal, flipped to the side of `wo`.
    pub ng: Vec3,
    /// True when the ray hit the triangle's back face (counter-clockwise winding is the front).
    pub back_face: bool,
    /// TEXCOORD_0 and TEXCOORD_1 at the hit (zero where the mesh has none).
    pub uv: [Vec2; 2],
    /// ∂P/∂u of the triangle for TEXCOORD_0 (zero when the UVs are degenerate or absent).
    pub dpdu: Vec3,
    /// ∂P/∂v of the triangle for TEXCOORD_0 (v grows down the image).
    pub dpdv: Vec3,
    /// Interpolated glTF TANGENT (xyz, w = handedness), when the mesh has (or was given) tangents.
    pub tangent: Option<glam::Vec4>,
    /// Texture frame of DESIGN.md §2: t = t_u, b = t_v (toward increasing v), n = shading normal
    /// (flipped to the side of `wo`, like `ng`).
    pub frame: Frame,
    /// True when the frame's tangents are arbitrary (no UVs, or zero-area UV triangle).
    pub uv_degenerate: bool,
    /// Triangle index (input order).
    pub triangle: u32,
    /// Material slot index.
    pub material: u32,
    /// Barycentrics (b1, b2) of the hit: P = (1 − b1 − b2)·v0 + b1·v1 + b2·v2.
    pub bary: Vec2,
}

impl SurfaceInteraction {
    /// Origin for a ray leaving the surface toward `w`: the hit point pushed off the surface
    /// along the geometric normal on `w`'s side, scaled to the point's magnitude, so the ray does
    /// not re-hit its own triangle.
    #[inline]
    pub fn spawn_origin(&self, w: Vec3) -> Vec3 {
        let eps = 1e-4 * (1.0 + self.p.abs().max_element());
        let n = if w.dot(self.ng) >= 0.0 {
            self.ng
        } else {
            -self.ng
        };
        self.p + n * eps
    }
}
