//! glTF animations on files these tests write: every interpolation mode against hand-computed
//! poses at and between keys (cubic tangents included), a moving camera and a moving light against
//! static files holding the hand-computed transform, a moving object whose texture frame moves with
//! it, malformed channels; and the Khronos CesiumMilkTruck's turning wheels.

mod common;

use glam::{Mat4, Quat, Vec2, Vec3};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use tracer::animation::AnimationSelect;
use tracer::env::Environment;
use tracer::pose::{PoseState, Target};
use tracer::{RenderSettings, Scene, render};

/// A glTF file under construction: float accessors in one external `.bin` buffer.
#[derive(Default)]
struct Doc {
    bin: Vec<u8>,
    views: Vec<String>,
    accessors: Vec<String>,
}

impl Doc {
    /// Adds a FLOAT accessor of `ty` (SCALAR, VEC3, VEC4) over `data`; returns its index.
    fn acc(&mut self, data: &[f32], ty: &str) -> usize {
        let n = match ty {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            _ => 4,
        };
        let offset = self.bin.len();
        for v in data {
            self.bin.extend_from_slice(&v.to_le_bytes());
        }
        let mut lo = vec![f32::INFINITY; n];
        let mut hi = vec![f32::NEG_INFINITY; n];
        for c in data.chunks(n) {
            for k in 0..n {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        self.views.push(format!(
            r#"{{"buffer":0,"byteOffset":{offset},"byteLength":{}}}"#,
            data.len() * 4
        ));
        self.accessors.push(format!(
            r#"{{"bufferView":{},"componentType":5126,"count":{},"type":"{ty}","min":{lo:?},"max":{hi:?}}}"#,
            self.views.len() - 1,
            data.len() / n
        ));
        self.accessors.len() - 1
    }

    /// A 2×2 quad in the xy plane facing +z (two triangles, non-indexed), with normals, UVs and,
    /// if asked, tangents along +x. Returns the mesh JSON.
    fn quad(&mut self, tangents: bool) -> String {
        let c = [
            [-1.0, -1.0],
            [1.0, -1.0],
            [1.0, 1.0],
            [-1.0, -1.0],
            [1.0, 1.0],
            [-1.0, 1.0],
        ];
        let p: Vec<f32> = c.iter().flat_map(|q| [q[0], q[1], 0.0]).collect();
        let n: Vec<f32> = c.iter().flat_map(|_| [0.0, 0.0, 1.0]).collect();
        let uv: Vec<f32> = c
            .iter()
            .flat_map(|q| [(q[0] + 1.0) / 2.0, (1.0 - q[1]) / 2.0])
            .collect();
        let (pa, na, ua) = (
            self.acc(&p, "VEC3"),
            self.acc(&n, "VEC3"),
            self.acc(&uv, "VEC2"),
        );
        let mut attrs = format!(r#""POSITION":{pa},"NORMAL":{na},"TEXCOORD_0":{ua}"#);
        if tangents {
            let t: Vec<f32> = c.iter().flat_map(|_| [1.0, 0.0, 0.0, 1.0]).collect();
            let ta = self.acc(&t, "VEC4");
            write!(attrs, r#","TANGENT":{ta}"#).unwrap();
        }
        format!(r#"{{"primitives":[{{"attributes":{{{attrs}}}}}]}}"#)
    }

    /// A sampler JSON over keyframe `times` and flat `values`.
    fn sampler(&mut self, times: &[f32], values: &[f32], ty: &str, interp: &str) -> String {
        let i = self.acc(times, "SCALAR");
        let o = self.acc(values, ty);
        format!(r#"{{"input":{i},"output":{o},"interpolation":"{interp}"}}"#)
    }

    /// Writes `name.gltf` (+ `.bin`) into `dir` with the given top-level members.
    fn write(&self, dir: &Path, name: &str, members: &str) -> PathBuf {
        std::fs::write(dir.join(format!("{name}.bin")), &self.bin).unwrap();
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_lights_punctual"],
            "buffers":[{{"byteLength":{},"uri":"{name}.bin"}}],
            "bufferViews":[{}],"accessors":[{}],{members}}}"#,
            self.bin.len(),
            self.views.join(","),
            self.accessors.join(",")
        );
        let path = dir.join(format!("{name}.gltf"));
        std::fs::write(&path, json).unwrap();
        path
    }
}

fn load(path: &Path) -> Scene {
    tracer::loader::load_gltf(path).unwrap_or_else(|e| panic!("{e}"))
}

/// Poses `scene` at `time` with every animation playing.
fn pose_at(scene: &mut Scene, time: f32) {
    let rig = scene.rig.clone().expect("an animated scene has a rig");
    let anims = AnimationSelect::All
        .resolve(&rig.animations, &scene.source)
        .unwrap();
    let mut state = PoseState::rest(&rig);
    rig.pose(scene, &anims, time, &mut state);
}

/// The first vertex of node `node`'s mesh.
fn first_vertex(scene: &Scene, node: u32) -> tracer::scene::Vertex {
    let rig = scene.rig.as_ref().unwrap();
    let b = rig
        .bindings
        .iter()
        .find(|b| b.path.last() == Some(&node) && matches!(b.target, Target::Mesh { .. }))
        .unwrap();
    match &b.target {
        Target::Mesh { vertices, .. } => scene.vertices[vertices.start as usize],
        _ => unreachable!(),
    }
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

#[test]
fn step_linear_and_cubic_translations_at_and_between_keys() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = Doc::default();
    let mesh = d.quad(false);
    let times = [0.0, 1.0, 3.0];
    let keys = [0.0, 0.0, 0.0, 2.0, 4.0, 0.0, 2.0, 0.0, -6.0];
    let step = d.sampler(&times, &keys, "VEC3", "STEP");
    let linear = d.sampler(&times, &keys, "VEC3", "LINEAR");
    // Per key: in-tangent, value, out-tangent.
    let cubic_values = [
        9.0, 9.0, 9.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, // key 0
        0.0, 2.0, 0.0, 2.0, 4.0, 0.0, 3.0, 0.0, 0.0, // key 1
        0.0, 0.0, 4.0, 2.0, 0.0, -6.0, 7.0, 7.0, 7.0, // key 2
    ];
    let cubic = d.sampler(&times, &cubic_values, "VEC3", "CUBICSPLINE");
    let ch = |s: usize, n: usize| {
        format!(r#"{{"sampler":{s},"target":{{"node":{n},"path":"translation"}}}}"#)
    };
    let path = d.write(
        dir.path(),
        "modes",
        &format!(
            r#""meshes":[{mesh}],"nodes":[{{"mesh":0}},{{"mesh":0}},{{"mesh":0}}],
            "scenes":[{{"nodes":[0,1,2]}}],"scene":0,
            "animations":[{{"name":"move","samplers":[{step},{linear},{cubic}],"channels":[{},{},{}]}}]"#,
            ch(0, 0),
            ch(1, 1),
            ch(2, 2)
        ),
    );
    let rest = load(&path);
    let local = Vec3::new(-1.0, -1.0, 0.0);
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    // (time, STEP, LINEAR, CUBICSPLINE) worked out by hand from the specification's formulas:
    // cubic at s = 1/2 is v0/2 + Δt·b0/8 + v1/2 − Δt·a1/8.
    let cases = [
        (-1.0, v(0.0, 0.0, 0.0), v(0.0, 0.0, 0.0), v(0.0, 0.0, 0.0)),
        (0.0, v(0.0, 0.0, 0.0), v(0.0, 0.0, 0.0), v(0.0, 0.0, 0.0)),
        (0.5, v(0.0, 0.0, 0.0), v(1.0, 2.0, 0.0), v(1.125, 1.75, 0.0)),
        (1.0, v(2.0, 4.0, 0.0), v(2.0, 4.0, 0.0), v(2.0, 4.0, 0.0)),
        (2.0, v(2.0, 4.0, 0.0), v(2.0, 2.0, -3.0), v(2.75, 2.0, -4.0)),
        (3.0, v(2.0, 0.0, -6.0), v(2.0, 0.0, -6.0), v(2.0, 0.0, -6.0)),
        (7.0, v(2.0, 0.0, -6.0), v(2.0, 0.0, -6.0), v(2.0, 0.0, -6.0)),
    ];
    for (t, s, l, c) in cases {
        let mut scene = rest.clone();
        pose_at(&mut scene, t);
        for (node, want) in [(0, s), (1, l), (2, c)] {
            let got = first_vertex(&scene, node).p;
            assert!(
                close(got, local + want, 1e-5),
                "t={t} node {node}: {got} vs {}",
                local + want
            );
        }
    }
}

#[test]
fn linear_rotation_and_scale_move_positions_normals_tangents_and_areas() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = Doc::default();
    let mesh = d.quad(true);
    let q90 = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
    let rot = d.sampler(
        &[0.0, 2.0],
        &[0.0, 0.0, 0.0, 1.0, q90.x, q90.y, q90.z, q90.w],
        "VEC4",
        "LINEAR",
    );
    let scale = d.sampler(
        &[0.0, 2.0],
        &[1.0, 1.0, 1.0, 3.0, 3.0, 3.0],
        "VEC3",
        "LINEAR",
    );
    let path = d.write(
        dir.path(),
        "rot",
        &format!(
            r#""meshes":[{mesh}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0,
            "animations":[{{"samplers":[{rot},{scale}],"channels":[
              {{"sampler":0,"target":{{"node":0,"path":"rotation"}}}},
              {{"sampler":1,"target":{{"node":0,"path":"scale"}}}}]}}]"#
        ),
    );
    let mut scene = load(&path);
    pose_at(&mut scene, 1.0);
    // Halfway: 45° about z and scale 2. (−1, −1, 0) → 2·(0, −√2, 0).
    let v = first_vertex(&scene, 0);
    let s2 = std::f32::consts::SQRT_2;
    assert!(close(v.p, Vec3::new(0.0, -2.0 * s2, 0.0), 1e-5), "{}", v.p);
    assert!(close(v.n, Vec3::Z, 1e-6), "{}", v.n);
    let h = s2 / 2.0;
    assert!(
        close(v.tangent.truncate(), Vec3::new(h, h, 0.0), 1e-6),
        "{}",
        v.tangent
    );
    assert_eq!(v.tangent.w, 1.0);
    for t in &scene.triangles {
        assert!((t.area - 8.0).abs() < 1e-4, "area {}", t.area);
        assert!(close(t.ng, Vec3::Z, 1e-6));
        // dP/du follows the rotated, scaled x axis: |dP/du| = 2 (quad side 2 → 4, UV side 1).
        assert!(
            close(t.dpdu, Vec3::new(4.0 * h, 4.0 * h, 0.0), 1e-4),
            "{}",
            t.dpdu
        );
    }
}

#[test]
fn a_mirroring_scale_keeps_the_front_face_and_flips_tangent_handedness() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = Doc::default();
    let mesh = d.quad(true);
    let scale = d.sampler(
        &[0.0, 1.0],
        &[1.0, 1.0, 1.0, -1.0, 1.0, 1.0],
        "VEC3",
        "STEP",
    );
    let path = d.write(
        dir.path(),
        "mirror",
        &format!(
            r#""meshes":[{mesh}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0,
            "animations":[{{"samplers":[{scale}],"channels":[{{"sampler":0,"target":{{"node":0,"path":"scale"}}}}]}}]"#
        ),
    );
    let mut scene = load(&path);
    pose_at(&mut scene, 1.0);
    for t in &scene.triangles {
        assert!(close(t.ng, Vec3::Z, 1e-6), "{}", t.ng);
        for &i in &t.v {
            let v = scene.vertices[i as usize];
            assert!(close(v.n, Vec3::Z, 1e-6));
            assert!(close(v.tangent.truncate(), Vec3::NEG_X, 1e-6));
            assert_eq!(v.tangent.w, -1.0);
        }
    }
}

/// A lit quad seen by a camera; `camera` and `light` are node JSON members (translation etc.),
/// `animations` the animations member (or empty).
fn stage(
    dir: &Path,
    name: &str,
    camera: &str,
    light: &str,
    animations: Option<&dyn Fn(&mut Doc) -> String>,
) -> PathBuf {
    let mut d = Doc::default();
    let mesh = d.quad(false);
    let anim = animations.map(|f| f(&mut d)).unwrap_or_default();
    d.write(
        dir,
        name,
        &format!(
            r#""extensions":{{"KHR_lights_punctual":{{"lights":[{{"type":"point","intensity":20.0}}]}}}},
            "cameras":[{{"type":"perspective","perspective":{{"yfov":0.9,"znear":0.01}}}}],
            "meshes":[{mesh}],
            "nodes":[{{"mesh":0,"scale":[3,3,1]}},{{"camera":0,{camera}}},
                     {{"extensions":{{"KHR_lights_punctual":{{"light":0}}}},{light}}}],
            "scenes":[{{"nodes":[0,1,2]}}],"scene":0{anim}"#
        ),
    )
}

fn small_render(scene: &Scene) -> Vec<Vec3> {
    let settings = RenderSettings {
        width: 12,
        height: 10,
        spp: 2,
        max_depth: 2,
        threads: 2,
        environment: Environment::Constant(Vec3::splat(0.1)),
        ..RenderSettings::default()
    };
    render(scene, &settings, &|_, _| {}).unwrap().film.pixels
}

#[test]
fn a_moving_camera_renders_what_a_static_camera_there_renders() {
    let dir = tempfile::tempdir().unwrap();
    let anim = |d: &mut Doc| {
        let s = d.sampler(
            &[0.0, 2.0],
            &[0.0, 0.0, 5.0, 1.0, 0.5, 3.0],
            "VEC3",
            "LINEAR",
        );
        format!(
            r#","animations":[{{"samplers":[{s}],"channels":[{{"sampler":0,"target":{{"node":1,"path":"translation"}}}}]}}]"#
        )
    };
    let light = r#""translation":[0,0,2]"#;
    let moving = stage(
        dir.path(),
        "moving",
        r#""translation":[0,0,5]"#,
        light,
        Some(&anim),
    );
    // At t = 1: halfway, (0.5, 0.25, 4).
    let fixed = stage(
        dir.path(),
        "fixed",
        r#""translation":[0.5,0.25,4]"#,
        light,
        None,
    );
    let mut scene = load(&moving);
    let still = small_render(&scene);
    pose_at(&mut scene, 1.0);
    let want = load(&fixed);
    assert_eq!(scene.cameras[0].to_world, want.cameras[0].to_world);
    let posed = small_render(&scene);
    assert_eq!(posed, small_render(&want));
    assert_ne!(posed, still, "the camera moved, so the image must change");
}

#[test]
fn a_moving_light_renders_what_a_static_light_there_renders() {
    let dir = tempfile::tempdir().unwrap();
    let anim = |d: &mut Doc| {
        let s = d.sampler(
            &[0.0, 1.0, 2.0],
            &[0.0, 0.0, 2.0, 1.0, 0.0, 2.0, 1.0, 1.0, 1.0],
            "VEC3",
            "STEP",
        );
        format!(
            r#","animations":[{{"name":"lamp","samplers":[{s}],"channels":[{{"sampler":0,"target":{{"node":2,"path":"translation"}}}}]}}]"#
        )
    };
    let camera = r#""translation":[0,0,4]"#;
    let moving = stage(
        dir.path(),
        "moving",
        camera,
        r#""translation":[0,0,2]"#,
        Some(&anim),
    );
    let fixed = stage(
        dir.path(),
        "fixed",
        camera,
        r#""translation":[1,0,2]"#,
        None,
    );
    let mut scene = load(&moving);
    // STEP: from t = 1 until 2 the light is at the second key.
    pose_at(&mut scene, 1.5);
    let want = load(&fixed);
    assert_eq!(scene.lights, want.lights);
    assert_eq!(small_render(&scene), small_render(&want));
}

/// The object, camera and light move together (one rigid motion of their parent): the texture
/// frame moves with the object, so every texture-space direction a BTF would see — toward the
/// camera and toward the light, at the same surface point — is unchanged, with and without
/// TANGENT (the frame then comes from dP/du, dP/dv).
#[test]
fn a_rigid_motion_leaves_texture_space_angles_unchanged() {
    for tangents in [true, false] {
        let dir = tempfile::tempdir().unwrap();
        let mut d = Doc::default();
        let mesh = d.quad(tangents);
        let q = Quat::from_axis_angle(Vec3::new(1.0, 2.0, -0.5).normalize(), 1.1);
        let rot = d.sampler(
            &[0.0, 1.0],
            &[0.0, 0.0, 0.0, 1.0, q.x, q.y, q.z, q.w],
            "VEC4",
            "LINEAR",
        );
        let tr = d.sampler(
            &[0.0, 1.0],
            &[0.0, 0.0, 0.0, 3.0, -1.0, 2.0],
            "VEC3",
            "LINEAR",
        );
        let path = d.write(
            dir.path(),
            "rig",
            &format!(
                r#""meshes":[{mesh}],"nodes":[{{"children":[1]}},{{"mesh":0,"rotation":[0,0,0.2588190,0.9659258]}}],
                "scenes":[{{"nodes":[0]}}],"scene":0,
                "animations":[{{"samplers":[{rot},{tr}],"channels":[
                  {{"sampler":0,"target":{{"node":0,"path":"rotation"}}}},
                  {{"sampler":1,"target":{{"node":0,"path":"translation"}}}}]}}]"#
            ),
        );
        let rest = load(&path);
        let mut posed = rest.clone();
        pose_at(&mut posed, 1.0);
        let motion = Mat4::from_rotation_translation(q, Vec3::new(3.0, -1.0, 2.0));
        let eye = Vec3::new(0.3, -0.4, 3.0);
        let lamp = Vec3::new(-2.0, 1.0, 1.5);
        for (tri, bary) in [(0u32, Vec2::new(0.2, 0.3)), (1, Vec2::new(0.5, 0.1))] {
            let (p0, _, _) = rest.point_on(tri, bary);
            let p1 = motion.transform_point3(p0);
            let (pp, _, _) = posed.point_on(tri, bary);
            assert!(close(pp, p1, 1e-5), "{pp} vs {p1}");
            let d0 = (p0 - eye).normalize();
            let d1 = (p1 - motion.transform_point3(eye)).normalize();
            let a = rest.interaction(tri, bary, 1.0, eye, d0);
            let b = posed.interaction(tri, bary, 1.0, motion.transform_point3(eye), d1);
            assert_eq!(a.uv, b.uv);
            let wi0 = (lamp - p0).normalize();
            let wi1 = (motion.transform_point3(lamp) - p1).normalize();
            for (w0, w1) in [(a.wo, b.wo), (wi0, wi1)] {
                let (l0, l1) = (a.frame.to_local(w0), b.frame.to_local(w1));
                assert!(close(l0, l1, 2e-5), "tangents {tangents}: {l0} vs {l1}");
            }
            assert!(close(
                motion.transform_vector3(a.frame.t_u),
                b.frame.t_u,
                2e-5
            ));
        }
    }
}

#[test]
fn malformed_channels_are_errors_naming_animation_channel_and_accessor() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[f32], &[f32], &str, &str); 2] = [
        (&[0.0, 2.0, 1.0], &[0.0; 9], "LINEAR", "increase strictly"),
        (
            &[0.0, 1.0],
            &[0.0; 6],
            "CUBICSPLINE",
            "need 6 CubicSpline values, but accessor",
        ),
    ];
    for (times, values, interp, want) in cases {
        let mut d = Doc::default();
        let mesh = d.quad(false);
        let s = d.sampler(times, values, "VEC3", interp);
        let path = d.write(
            dir.path(),
            "bad",
            &format!(
                r#""meshes":[{mesh}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0,
                "animations":[{{"name":"oops","samplers":[{s}],"channels":[{{"sampler":0,"target":{{"node":0,"path":"translation"}}}}]}}]"#
            ),
        );
        let msg = tracer::loader::load_gltf(&path).unwrap_err().to_string();
        assert!(
            msg.contains("bad.gltf")
                && msg.contains("animation 0 (oops) channel 0")
                && msg.contains(want),
            "{msg}"
        );
    }
}

#[test]
fn morph_weight_channels_are_reported_as_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = Doc::default();
    let mesh = d.quad(false);
    let s = d.sampler(&[0.0, 1.0], &[0.0, 1.0], "SCALAR", "LINEAR");
    let path = d.write(
        dir.path(),
        "morph",
        &format!(
            r#""meshes":[{mesh}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0,
            "animations":[{{"samplers":[{s}],"channels":[{{"sampler":0,"target":{{"node":0,"path":"weights"}}}}]}}]"#
        ),
    );
    let scene = load(&path);
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("morph target") && w.contains("ignored")),
        "{:?}",
        scene.warnings
    );
}

/// A mesh with a morph target and default weights, and a skin: both are named as ignored, and the
/// mesh keeps its base shape.
#[test]
fn morph_targets_and_skins_are_reported_as_ignored_and_the_base_shape_renders() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = Doc::default();
    let mesh = d.quad(false);
    let shift: Vec<f32> = (0..6).flat_map(|_| [0.0, 0.0, 0.5]).collect();
    let target = d.acc(&shift, "VEC3");
    // The quad's primitive with a POSITION target, and weight 1 by default.
    let mesh = mesh.replacen(
        "}}]}",
        &format!(r#"}},"targets":[{{"POSITION":{target}}}]}}],"weights":[1.0]}}"#),
        1,
    );
    let path = d.write(
        dir.path(),
        "skinned",
        &format!(
            r#""meshes":[{mesh}],"nodes":[{{"mesh":0,"skin":0}},{{"name":"joint"}}],
            "skins":[{{"joints":[1]}}],"scenes":[{{"nodes":[0,1]}}],"scene":0"#
        ),
    );
    let scene = load(&path);
    let has = |a: &str, b: &str| {
        scene
            .warnings
            .iter()
            .any(|w| w.contains(a) && w.contains(b))
    };
    assert!(
        has("morph targets of 1 mesh", "ignored"),
        "{:?}",
        scene.warnings
    );
    assert!(has("skins", "ignored"), "{:?}", scene.warnings);
    assert!(
        scene.vertices.iter().all(|v| v.p.z == 0.0),
        "the base shape, not the morphed one"
    );
}

/// CesiumMilkTruck (Khronos sample): animation "Wheels" turns both wheel nodes about their axle
/// (LINEAR rotation, 31 keys over 1.25 s, one per frame at 24 fps). Frame 0's key is the rest
/// pose's rotation (as −q), so it renders the still image bit for bit; frame 15 turns each wheel
/// vertex about the axle by the angle between the keys while the body stays put, and the image
/// changes.
#[test]
fn cesium_milk_truck_wheels_turn_as_the_animation_says() {
    let path = common::workspace_root()
        .join("../shared/gltf-samples/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf");
    if !path.is_file() {
        println!("NOTICE: ../shared/gltf-samples not found; CesiumMilkTruck test skipped");
        return;
    }
    let rest = load(&path);
    let rig = rest.rig.clone().unwrap();
    let anims = AnimationSelect::parse("Wheels")
        .resolve(&rig.animations, &path)
        .unwrap();
    assert_eq!(anims[0].channels.len(), 2);
    let still = small_render(&rest);

    let mut frame0 = rest.clone();
    let change = rig.pose(&mut frame0, &anims, 0.0 / 24.0, &mut PoseState::rest(&rig));
    assert_eq!(change.triangles, 0, "frame 0 is the rest pose");
    assert_eq!(small_render(&frame0), still);

    let mut frame15 = rest.clone();
    let t = 15.0 / 24.0;
    let change = rig.pose(&mut frame15, &anims, t, &mut PoseState::rest(&rig));
    assert!(change.triangles > 0);
    let locals = rig.local_matrices(&anims, t);
    let mut wheels = 0;
    let mut moved = vec![false; rest.vertices.len()];
    for b in &rig.bindings {
        let Target::Mesh { vertices, .. } = &b.target else {
            continue;
        };
        let node = *b.path.last().unwrap() as usize;
        let channel = anims[0].channels.iter().find(|c| c.node as usize == node);
        let Some(channel) = channel else { continue };
        wheels += 1;
        // The turn in world space: about the wheel node's world y axis (its local rotations are
        // about y) through its origin, by the angle between rest and keyed rotations.
        let rest_q = match rig.nodes[node] {
            tracer::pose::LocalTransform::Trs { rotation, .. } => rotation,
            _ => panic!("wheel with a matrix"),
        };
        let key_q = Quat::from_vec4(channel.sample(t));
        let angle = (key_q * rest_q.inverse()).to_axis_angle().1;
        let world = rig.world(b, &locals);
        let axis = world.transform_vector3(Vec3::Y).normalize();
        let centre = world.w_axis.truncate();
        let range = vertices.start as usize..vertices.end as usize;
        moved[range.clone()].fill(true);
        for i in range {
            let (a, p) = (rest.vertices[i].p - centre, frame15.vertices[i].p - centre);
            let (a, p) = (a - axis * a.dot(axis), p - axis * p.dot(axis));
            if a.length() < 1e-3 {
                continue;
            }
            assert!((a.length() - p.length()).abs() < 1e-4, "radius kept");
            let turned = a.normalize().dot(p.normalize()).clamp(-1.0, 1.0).acos();
            let want = if angle > std::f32::consts::PI {
                2.0 * std::f32::consts::PI - angle
            } else {
                angle
            };
            assert!((turned - want).abs() < 2e-3, "turned {turned} want {want}");
        }
    }
    assert_eq!(wheels, 2);
    for (i, m) in moved.iter().enumerate() {
        if !m {
            assert_eq!(
                rest.vertices[i].p, frame15.vertices[i].p,
                "the body does not move"
            );
        }
    }
    assert_ne!(small_render(&frame15), still);
}
