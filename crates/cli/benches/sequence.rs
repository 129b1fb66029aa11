//! A 24-frame sequence of the demo scene (`assets/demo`, two BTF datasets), given an animation by
//! this bench: the camera dollies and turns, the left cushion slides. Measured in one run (the
//! machine is shared and noisy: compare the ratios, not the absolute times):
//!
//! 1. `btf-trace --frames 1..24` (scene, BTF datasets, tile sets and caches loaded once) versus 24
//!    separate `btf-trace --frame F` runs (each loads everything again, as a naive farm task does);
//!    with `--bvh-update rebuild` the 24 files of both are byte-identical; a refitted BVH
//!    traverses in another order, and hits that tie may pick the other triangle (count printed);
//! 2. per frame, BVH rebuild versus refit of the first frame's tree (`tracer::refit`): update time,
//!    and render time with each BVH (a refitted tree is looser, so rays cost more).
//!
//! `cargo bench -p btf-trace --bench sequence` (add `-- --quick` for smaller images).

use glam::Vec3;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use tracer::accel::Accel;
use tracer::animation::AnimationSelect;
use tracer::env::Environment;
use tracer::pose::PoseState;
use tracer::refit::RefitAccel;
use tracer::{RenderSettings, render_with_accel};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The demo with animation "shot" over 1 s: the camera (node 4) moves from its place to
/// (0.5, 0.8, 1.9) turning 12° about y, the left cushion (node 0) slides by (0.25, 0, 0.2).
fn animated_demo(dir: &Path) -> PathBuf {
    let demo = root().join("assets/demo");
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(demo.join("demo.gltf")).unwrap()).unwrap();
    // BTF folders are relative to the scene: make them absolute for the copy in `dir`.
    for m in doc["materials"].as_array_mut().unwrap() {
        if let Some(b) = m.pointer_mut("/extras/btf") {
            let abs = demo.join(b.as_str().unwrap()).canonicalize().unwrap();
            *b = serde_json::Value::String(abs.to_string_lossy().into_owned());
        }
    }
    let node = |i: usize, key: &str| -> Vec<f32> {
        doc["nodes"][i][key]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap() as f32)
            .collect()
    };
    let (cam_t, cam_r, cushion_t) = (
        node(4, "translation"),
        node(4, "rotation"),
        node(0, "translation"),
    );
    let q0 = glam::Quat::from_slice(&cam_r);
    let q1 = glam::Quat::from_rotation_y(12f32.to_radians()) * q0;
    let mut data: Vec<f32> = vec![0.0, 1.0];
    data.extend(&cam_t);
    data.extend([0.5, 0.8, 1.9]);
    data.extend(q0.to_array());
    data.extend(q1.to_array());
    data.extend(&cushion_t);
    data.extend([cushion_t[0] + 0.25, cushion_t[1], cushion_t[2] + 0.2]);
    let bin: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(dir.join("shot.bin"), &bin).unwrap();
    let buffer = doc["buffers"].as_array().unwrap().len();
    doc["buffers"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"byteLength": bin.len(), "uri": "shot.bin"}));
    let v0 = doc["bufferViews"].as_array().unwrap().len();
    let a0 = doc["accessors"].as_array().unwrap().len();
    // (offset in floats, floats, type)
    let parts = [
        (0, 2, "SCALAR"),
        (2, 6, "VEC3"),
        (8, 8, "VEC4"),
        (16, 6, "VEC3"),
    ];
    for (k, &(off, n, ty)) in parts.iter().enumerate() {
        doc["bufferViews"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!(
            {"buffer": buffer, "byteOffset": off * 4, "byteLength": n * 4}));
        let mut acc = serde_json::json!({"bufferView": v0 + k, "componentType": 5126,
            "count": 2, "type": ty});
        if ty == "SCALAR" {
            acc["min"] = serde_json::json!([0.0]);
            acc["max"] = serde_json::json!([1.0]);
        }
        doc["accessors"].as_array_mut().unwrap().push(acc);
    }
    let sampler = |out: usize| serde_json::json!({"input": a0, "output": a0 + out, "interpolation": "LINEAR"});
    doc["animations"] = serde_json::json!([{"name": "shot",
        "samplers": [sampler(1), sampler(2), sampler(3)],
        "channels": [
            {"sampler": 0, "target": {"node": 4, "path": "translation"}},
            {"sampler": 1, "target": {"node": 4, "path": "rotation"}},
            {"sampler": 2, "target": {"node": 0, "path": "translation"}}]}]);
    let path = dir.join("shot.gltf");
    std::fs::write(&path, serde_json::to_string(&doc).unwrap()).unwrap();
    path
}

fn run(scene: &Path, common: &[String], args: &[&str]) -> Duration {
    let t = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_btf-trace"))
        .arg(scene)
        .args(common)
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    t.elapsed()
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (width, spp) = if quick { (96, 2) } else { (200, 4) };
    let dir = tempfile::tempdir().unwrap();
    let scene = animated_demo(dir.path());
    let tiles = dir.path().join("tiles");
    std::fs::create_dir_all(&tiles).unwrap();
    let common: Vec<String> = [
        "--width",
        &width.to_string(),
        "--spp",
        &spp.to_string(),
        "--btf-tile-cache",
        tiles.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    println!(
        "sequence bench: demo + camera/cushion animation, 24 frames at {width} px wide, {spp} spp"
    );
    // Warm-up: analyse the tile sets once (cached in `tiles`), so both variants read them.
    run(
        &scene,
        &common,
        &[
            "--frame",
            "1",
            "-o",
            dir.path().join("warm.exr").to_str().unwrap(),
        ],
    );

    let once = run(
        &scene,
        &common,
        &[
            "--frames",
            "1..24",
            "--bvh-update",
            "refit",
            "-o",
            dir.path().join("seq_####.exr").to_str().unwrap(),
        ],
    );
    let rebuilt = run(
        &scene,
        &common,
        &[
            "--frames",
            "1..24",
            "--bvh-update",
            "rebuild",
            "-o",
            dir.path().join("reb_####.exr").to_str().unwrap(),
        ],
    );
    let mut separate = Duration::ZERO;
    for f in 1..=24 {
        let out = dir.path().join(format!("one_{f:04}.exr"));
        separate += run(
            &scene,
            &common,
            &["--frame", &f.to_string(), "-o", out.to_str().unwrap()],
        );
    }
    let identical = |prefix: &str| {
        (1..=24)
            .filter(|f| {
                let a = std::fs::read(dir.path().join(format!("{prefix}_{f:04}.exr"))).unwrap();
                let b = std::fs::read(dir.path().join(format!("one_{f:04}.exr"))).unwrap();
                a == b
            })
            .count()
    };
    println!(
        "  loaded once (--bvh-update refit): {:.2} s, {}/24 frames byte-identical to separate runs; \
         loaded once (rebuild): {:.2} s, {}/24 identical; 24 separate runs: {:.2} s; \
         ratio separate/once {:.2}x (refit), {:.2}x (rebuild)",
        once.as_secs_f64(),
        identical("seq"),
        rebuilt.as_secs_f64(),
        identical("reb"),
        separate.as_secs_f64(),
        separate.as_secs_f64() / once.as_secs_f64(),
        separate.as_secs_f64() / rebuilt.as_secs_f64()
    );

    // BVH per frame: rebuild versus refit, and what each costs the render.
    let mut s = tracer::loader::load_gltf(&scene).unwrap();
    let rig = s.rig.clone().unwrap();
    let anims = AnimationSelect::All
        .resolve(&rig.animations, &scene)
        .unwrap();
    let mut state = PoseState::rest(&rig);
    rig.pose(&mut s, &anims, 1.0 / 24.0, &mut state);
    let (mut refit, _) = RefitAccel::from_scene(&s);
    let settings = RenderSettings {
        width,
        height: width * 2 / 3,
        spp,
        environment: Environment::Constant(Vec3::splat(0.5)),
        ..RenderSettings::default()
    };
    let (mut t_build, mut t_refit, mut r_build, mut r_refit) = (
        Duration::ZERO,
        Duration::ZERO,
        Duration::ZERO,
        Duration::ZERO,
    );
    let mut same = 0;
    for f in 1..=24 {
        rig.pose(&mut s, &anims, f as f32 / 24.0, &mut state);
        let t = Instant::now();
        let a = Accel::from_scene(&s);
        t_build += t.elapsed();
        let t = Instant::now();
        let b = refit.refit_scene(&s);
        t_refit += t.elapsed();
        // Alternate the order so drift in machine load falls on both.
        let (ia, ib) = if f % 2 == 0 {
            let t = Instant::now();
            let ia = render_with_accel(&s, &a, &settings, &|_, _| {}).unwrap();
            r_build += t.elapsed();
            let t = Instant::now();
            let ib = render_with_accel(&s, &b, &settings, &|_, _| {}).unwrap();
            r_refit += t.elapsed();
            (ia, ib)
        } else {
            let t = Instant::now();
            let ib = render_with_accel(&s, &b, &settings, &|_, _| {}).unwrap();
            r_refit += t.elapsed();
            let t = Instant::now();
            let ia = render_with_accel(&s, &a, &settings, &|_, _| {}).unwrap();
            r_build += t.elapsed();
            (ia, ib)
        };
        same += (ia.film.pixels == ib.film.pixels) as usize;
    }
    println!(
        "  BVH over {} triangles, 24 frames: rebuild {:.2} ms/frame, refit {:.2} ms/frame ({:.1}x faster); \
         render {:.1} ms/frame with rebuilt, {:.1} ms/frame with refitted BVH ({:.3}x); {same}/24 images identical",
        s.triangles.len(),
        t_build.as_secs_f64() * 1e3 / 24.0,
        t_refit.as_secs_f64() * 1e3 / 24.0,
        t_build.as_secs_f64() / t_refit.as_secs_f64(),
        r_build.as_secs_f64() * 1e3 / 24.0,
        r_refit.as_secs_f64() * 1e3 / 24.0,
        r_refit.as_secs_f64() / r_build.as_secs_f64()
    );
}
