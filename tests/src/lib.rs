//! Fixtures for the end-to-end tests in `tests/tests/`: small glTF scenes written from code, a
//! scratch folder per test, and the path of the `btf-trace` binary.
//!
//! Scenes are generated rather than stored so that each test states the geometry it relies on,
//! and so that malformed variants (NaN positions, indices out of range, …) are one field away.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};

/// A fresh, empty folder under the system temp dir, unique per call; removed on drop.
pub struct Scratch {
    dir: tempfile::TempDir,
}

impl Scratch {
    /// Makes a new folder whose name contains `tag` (for reading test failures).
    pub fn new(tag: &str) -> Scratch {
        let dir = tempfile::Builder::new()
            .prefix(&format!("btf-trace-test-{tag}-"))
            .tempdir()
            .expect("create scratch folder");
        Scratch { dir }
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// A path inside the folder.
    pub fn join(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
}

/// The render options of the error tables: an 8×8 image, one sample, two bounces — enough to
/// reach every check, too little to take time.
pub const SMALL_RENDER: [&str; 8] = [
    "--width",
    "8",
    "--height",
    "8",
    "--spp",
    "1",
    "--max-depth",
    "2",
];

/// The `btf-trace` binary that `cargo test --workspace` built next to this test executable.
///
/// Cargo builds a package's binaries whenever that package has integration tests, and
/// `crates/cli` has them, so the binary sits in the same profile folder as our `deps/`.
pub fn btf_trace_bin() -> PathBuf {
    let exe = std::env::current_exe().expect("current_exe");
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("test executable lives in target/<profile>/deps");
    let bin = profile_dir.join(format!("btf-trace{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "{} is missing: run the whole workspace (`cargo test --workspace`), which builds it",
        bin.display()
    );
    bin
}

/// The glTF camera of a [`Plane`] scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlaneCamera {
    /// Orthographic, looking straight down at the plane, framing it exactly.
    OrthoTop,
    /// Perspective, looking down the −Z axis from above and in front.
    Perspective,
}

/// A unit square plane in the xz-plane (y = 0, normal +y), spanning x, z ∈ [−½, ½], with UVs
/// (0,0) at (−½, −½) and u along +x, v along +z, lit by one directional light.
#[derive(Clone, Debug)]
pub struct Plane {
    /// Write TEXCOORD_0.
    pub uvs: bool,
    /// Rotate the UVs by 90° (u along +z, v along −x) to test azimuths.
    pub uv_rotated_90: bool,
    /// Name of the plane's material.
    pub material: String,
    /// Direction *toward* the light (unit), and its irradiance in W/m².
    pub light_dir: [f32; 3],
    /// Irradiance of the directional light (glTF intensity).
    pub irradiance: f32,
    /// The camera.
    pub camera: PlaneCamera,
    /// For the orthographic camera: direction toward the viewer (unit); default straight up.
    pub view_dir: [f32; 3],
    /// Replace the first position by NaN.
    pub nan_position: bool,
    /// Make the last index point past the vertex array.
    pub index_out_of_range: bool,
    /// Add a triangle of zero area (and so zero UV area).
    pub degenerate_triangle: bool,
    /// Make all UVs of the second triangle equal (zero UV area, non-zero area).
    pub degenerate_uvs: bool,
    /// Extensions listed in `extensionsRequired`.
    pub required_extensions: Vec<String>,
    /// Name a `.bin` that is not written.
    pub missing_buffer: bool,
    /// `extras` JSON for the material.
    pub material_extras: Option<Value>,
}

impl Default for Plane {
    fn default() -> Plane {
        Plane {
            uvs: true,
            uv_rotated_90: false,
            material: "cloth".to_string(),
            light_dir: [0.0, 1.0, 0.0],
            irradiance: 1.0,
            camera: PlaneCamera::OrthoTop,
            view_dir: [0.0, 1.0, 0.0],
            nan_position: false,
            index_out_of_range: false,
            degenerate_triangle: false,
            degenerate_uvs: false,
            required_extensions: Vec::new(),
            missing_buffer: false,
            material_extras: None,
        }
    }
}

/// A quaternion (x, y, z, w) that turns the −Z axis onto `dir` (unit), keeping +Y as up when possible.
fn quat_looking_along(dir: [f32; 3]) -> [f32; 4] {
    let d = glam::Vec3::from(dir).normalize();
    let up = if d.y.abs() > 0.999 {
        glam::Vec3::NEG_Z
    } else {
        glam::Vec3::Y
    };
    // Camera basis: x = right, y = up, z = −forward.
    let z = -d;
    let x = up.cross(z).normalize();
    let y = z.cross(x);
    let q = glam::Quat::from_mat3(&glam::Mat3::from_cols(x, y, z));
    q.to_array()
}

impl Plane {
    /// Writes `scene.gltf` and `scene.bin` into `dir` and returns the scene path.
    pub fn write(&self, dir: &Path) -> PathBuf {
        let mut pos: Vec<[f32; 3]> = vec![
            [-0.5, 0.0, -0.5],
            [0.5, 0.0, -0.5],
            [-0.5, 0.0, 0.5],
            [0.5, 0.0, 0.5],
        ];
        let mut uv: Vec<[f32; 2]> = if self.uv_rotated_90 {
            // u grows along +z, v along −x.
            vec![[0.0, 1.0], [0.0, 0.0], [1.0, 1.0], [1.0, 0.0]]
        } else {
            vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]
        };
        let mut idx: Vec<u32> = vec![0, 2, 1, 1, 2, 3];
        if self.degenerate_uvs {
            // The second triangle gets its own vertices, all with one UV.
            let base = pos.len() as u32;
            for &k in &[1usize, 2, 3] {
                pos.push(pos[k]);
                uv.push([0.25, 0.25]);
            }
            idx.truncate(3);
            idx.extend([base, base + 1, base + 2]);
        }
        if self.degenerate_triangle {
            let base = pos.len() as u32;
            for _ in 0..3 {
                pos.push([0.1, 0.0, 0.1]);
                uv.push([0.5, 0.5]);
            }
            idx.extend([base, base + 1, base + 2]);
        }
        if self.nan_position {
            pos[0][1] = f32::NAN;
        }
        if self.index_out_of_range {
            let last = idx.len() - 1;
            idx[last] = 1000;
        }
        let normals: Vec<[f32; 3]> = vec![[0.0, 1.0, 0.0]; pos.len()];

        let mut bin: Vec<u8> = Vec::new();
        let mut views = Vec::new();
        let mut push = |bytes: Vec<u8>, target: u32| {
            let offset = bin.len();
            bin.extend_from_slice(&bytes);
            while !bin.len().is_multiple_of(4) {
                bin.push(0);
            }
            views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target}));
            views.len() - 1
        };
        let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let pos_flat: Vec<f32> = pos.iter().flatten().copied().collect();
        let nrm_flat: Vec<f32> = normals.iter().flatten().copied().collect();
        let uv_flat: Vec<f32> = uv.iter().flatten().copied().collect();
        let v_pos = push(f32s(&pos_flat), 34962);
        let v_nrm = push(f32s(&nrm_flat), 34962);
        let v_uv = push(f32s(&uv_flat), 34962);
        let v_idx = push(idx.iter().flat_map(|i| i.to_le_bytes()).collect(), 34963);
        let n = pos.len();
        // min/max must not contain NaN in JSON; a NaN position is reported by our loader, not serde.
        let finite: Vec<[f32; 3]> = pos
            .iter()
            .copied()
            .filter(|p| p.iter().all(|c| c.is_finite()))
            .collect();
        let min: Vec<f32> = (0..3)
            .map(|k| finite.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min))
            .collect();
        let max: Vec<f32> = (0..3)
            .map(|k| {
                finite
                    .iter()
                    .map(|p| p[k])
                    .fold(f32::NEG_INFINITY, f32::max)
            })
            .collect();
        let mut accessors = vec![
            json!({"bufferView": v_pos, "componentType": 5126, "count": n, "type": "VEC3", "min": min, "max": max}),
            json!({"bufferView": v_nrm, "componentType": 5126, "count": n, "type": "VEC3"}),
            json!({"bufferView": v_idx, "componentType": 5125, "count": idx.len(), "type": "SCALAR"}),
        ];
        let mut attributes = json!({"POSITION": 0, "NORMAL": 1});
        if self.uvs {
            accessors.push(
                json!({"bufferView": v_uv, "componentType": 5126, "count": n, "type": "VEC2"}),
            );
            attributes["TEXCOORD_0"] = json!(3);
        }
        let mut material = json!({
            "name": self.material,
            "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}
        });
        if let Some(extras) = &self.material_extras {
            material["extras"] = extras.clone();
        }
        let camera = match self.camera {
            PlaneCamera::OrthoTop => {
                json!({"type": "orthographic", "orthographic": {"xmag": 0.5, "ymag": 0.5, "znear": 0.01, "zfar": 100.0}})
            }
            PlaneCamera::Perspective => {
                json!({"type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 1.0, "znear": 0.01}})
            }
        };
        let view = glam::Vec3::from(self.view_dir).normalize();
        let (cam_pos, cam_rot) = match self.camera {
            PlaneCamera::OrthoTop => (
                (view * 3.0).to_array(),
                quat_looking_along((-view).to_array()),
            ),
            PlaneCamera::Perspective => {
                let p = glam::Vec3::new(0.0, 1.2, 1.2);
                (
                    p.to_array(),
                    quat_looking_along((-p).normalize().to_array()),
                )
            }
        };
        let light_rot =
            quat_looking_along((-glam::Vec3::from(self.light_dir)).normalize().to_array());
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": "btf-trace tests"},
            "extensionsUsed": ["KHR_lights_punctual"],
            "extensions": {"KHR_lights_punctual": {"lights": [
                {"type": "directional", "color": [1.0, 1.0, 1.0], "intensity": self.irradiance}
            ]}},
            "scene": 0,
            "scenes": [{"nodes": [0, 1, 2]}],
            "nodes": [
                {"name": "plane", "mesh": 0},
                {"name": "camera", "camera": 0, "translation": cam_pos, "rotation": cam_rot},
                {"name": "sun", "rotation": light_rot, "extensions": {"KHR_lights_punctual": {"light": 0}}}
            ],
            "cameras": [camera],
            "meshes": [{"name": "plane_mesh", "primitives": [{"attributes": attributes, "indices": 2, "material": 0}]}],
            "materials": [material],
            "accessors": accessors,
            "bufferViews": views,
            "buffers": [{"byteLength": bin.len(), "uri": if self.missing_buffer { "missing.bin" } else { "scene.bin" }}]
        });
        if !self.required_extensions.is_empty() {
            let mut used: Vec<String> = vec!["KHR_lights_punctual".to_string()];
            used.extend(self.required_extensions.iter().cloned());
            doc["extensionsUsed"] = json!(used);
            doc["extensionsRequired"] = json!(self.required_extensions);
        }
        if !self.missing_buffer {
            std::fs::write(dir.join("scene.bin"), &bin).expect("write scene.bin");
        }
        let path = dir.join("scene.gltf");
        std::fs::write(&path, serde_json::to_string_pretty(&doc).expect("json"))
            .expect("write scene.gltf");
        path
    }
}

/// The slice files of a dataset folder (recursively), sorted.
pub fn dataset_slices(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let path = e.path();
            if path.is_dir() {
                stack.push(path);
            } else if btf::FileKind::from_path(&path).is_some() {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// Standard base64 with padding (for `data:` URIs of embedded glTF buffers).
pub fn base64(data: &[u8]) -> String {
    const T: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}
