//! Cameras: glTF perspective and orthographic projections placed by their node's world transform
//! (the camera looks down its local −Z with +Y up), and automatic framing of a scene's bounds.

use glam::{Mat4, Vec2, Vec3};

/// A glTF projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Perspective with vertical field of view `yfov` (radians) and an optional aspect ratio.
    Perspective {
        /// Vertical field of view in radians.
        yfov: f32,
        /// Width / height, when the file gives one.
        aspect_ratio: Option<f32>,
    },
    /// Orthographic with half-extents `xmag`, `ymag`.
    Orthographic {
        /// Horizontal half-extent.
        xmag: f32,
        /// Vertical half-extent.
        ymag: f32,
    },
}

/// A camera as the scene file describes it.
#[derive(Clone, Debug)]
pub struct CameraDesc {
    /// glTF camera name (or the node's name when the camera has none).
    pub name: Option<String>,
    /// Projection.
    pub projection: Projection,
    /// The node's world transform.
    pub to_world: Mat4,
}

impl CameraDesc {
    /// The image aspect ratio the file asks for, if any.
    pub fn aspect_ratio(&self) -> Option<f32> {
        match self.projection {
            Projection::Perspective { aspect_ratio, .. } => {
                aspect_ratio.filter(|a| *a > 0.0 && a.is_finite())
            }
            Projection::Orthographic { xmag, ymag } => {
                let a = xmag.abs() / ymag.abs();
                (a > 0.0 && a.is_finite()).then_some(a)
            }
        }
    }

    /// A perspective camera at `eye` looking at `target` (+Y up unless that is parallel to the
    /// view direction).
    pub fn look_at(eye: Vec3, target: Vec3, yfov: f32) -> CameraDesc {
        let f = (target - eye).normalize_or(Vec3::NEG_Z);
        let up0 = if f.cross(Vec3::Y).length_squared() < 1e-8 {
            Vec3::Z
        } else {
            Vec3::Y
        };
        let r = f.cross(up0).normalize();
        let u = r.cross(f);
        let to_world = Mat4::from_cols(
            r.extend(0.0),
            u.extend(0.0),
            (-f).extend(0.0),
            eye.extend(1.0),
        );
        CameraDesc {
            name: None,
            projection: Projection::Perspective {
                yfov,
                aspect_ratio: None,
            },
            to_world,
        }
    }

    /// A camera that frames the bounding sphere of `bounds`, looking down −Z as glTF's front
    /// view, with a 45° vertical field of view.
    pub fn frame_bounds(bounds: (Vec3, Vec3), aspect: f32) -> CameraDesc {
        let yfov = 45f32.to_radians();
        let center = 0.5 * (bounds.0 + bounds.1);
        let radius = (0.5 * (bounds.1 - bounds.0).length()).max(1e-3);
        // Half-angle of the narrower image axis.
        let half = if aspect >= 1.0 {
            yfov * 0.5
        } else {
            ((yfov * 0.5).tan() * aspect).atan()
        };
        let dist = radius / half.sin() * 1.05;
        // A little above and to the side, so boxes do not look flat.
        let dir = Vec3::new(0.35, 0.3, 1.0).normalize();
        let mut c = CameraDesc::look_at(center + dir * dist, center, yfov);
        c.name = Some("auto".into());
        c
    }
}

/// A camera ready to generate rays for a `width × height` image.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    origin: Vec3,
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    /// Half-extents of the image plane: at distance 1 (perspective) or in world units (ortho).
    half: Vec2,
    orthographic: bool,
}

impl Camera {
    /// Prepares `desc` for an image of the given size. The vertical extent comes from the file;
    /// the horizontal one follows the image's aspect ratio.
    pub fn new(desc: &CameraDesc, width: u32, height: u32) -> Camera {
        let aspect = width as f32 / height.max(1) as f32;
        let m = desc.to_world;
        let origin = m.w_axis.truncate();
        let right = m.x_axis.truncate().normalize_or(Vec3::X);
        let up = m.y_axis.truncate().normalize_or(Vec3::Y);
        let forward = (-m.z_axis.truncate()).normalize_or(Vec3::NEG_Z);
        let (half, orthographic) = match desc.projection {
            Projection::Perspective { yfov, .. } => {
                let ty = (0.5 * yfov.clamp(1e-4, 3.1)).tan();
                (Vec2::new(ty * aspect, ty), false)
            }
            Projection::Orthographic { ymag, .. } => {
                let y = ymag.abs().max(1e-6);
                (Vec2::new(y * aspect, y), true)
            }
        };
        Camera {
            origin,
            right,
            up,
            forward,
            half,
            orthographic,
        }
    }

    /// The ray through film position `film` in [0, 1]² (x right, y down): (origin, unit direction).
    #[inline]
    pub fn ray(&self, film: Vec2) -> (Vec3, Vec3) {
        let sx = (2.0 * film.x - 1.0) * self.half.x;
        let sy = (1.0 - 2.0 * film.y) * self.half.y;
        if self.orthographic {
            (self.origin + self.right * sx + self.up * sy, self.forward)
        } else {
            let d = (self.forward + self.right * sx + self.up * sy).normalize();
            (self.origin, d)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn untransformed_perspective_camera_looks_down_negative_z() {
        let desc = CameraDesc {
            name: None,
            projection: Projection::Perspective {
                yfov: 90f32.to_radians(),
                aspect_ratio: None,
            },
            to_world: Mat4::IDENTITY,
        };
        let cam = Camera::new(&desc, 100, 100);
        let (o, d) = cam.ray(Vec2::new(0.5, 0.5));
        assert_eq!(o, Vec3::ZERO);
        assert!((d - Vec3::NEG_Z).length() < 1e-6);
        // Top-left corner: up-left, 45° off axis in each direction for a 90° field of view.
        let (_, d) = cam.ray(Vec2::new(0.0, 0.0));
        assert!(
            (d - Vec3::new(-1.0, 1.0, -1.0).normalize()).length() < 1e-5,
            "{d}"
        );
    }

    #[test]
    fn orthographic_rays_are_parallel_and_span_ymag() {
        let desc = CameraDesc {
            name: None,
            projection: Projection::Orthographic {
                xmag: 2.0,
                ymag: 1.0,
            },
            to_world: Mat4::from_translation(Vec3::new(0.0, 0.0, 5.0)),
        };
        let cam = Camera::new(&desc, 200, 100);
        let (o, d) = cam.ray(Vec2::new(1.0, 0.0));
        assert_eq!(d, Vec3::NEG_Z);
        assert!((o - Vec3::new(2.0, 1.0, 5.0)).length() < 1e-6);
    }

    #[test]
    fn look_at_points_at_target() {
        let c = CameraDesc::look_at(Vec3::new(1.0, 2.0, 3.0), Vec3::ZERO, 0.8);
        let cam = Camera::new(&c, 10, 10);
        let (o, d) = cam.ray(Vec2::splat(0.5));
        assert!((d - (-o).normalize()).length() < 1e-5);
    }
}
