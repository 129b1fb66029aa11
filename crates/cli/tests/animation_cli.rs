//! `--frame`, `--frames`, `--fps`, `--animation` and frame patterns in output names, on the Cornell
//! box with an animated camera written by the test.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_btf-trace"))
}

fn cornell() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/cornell/cornell.gltf")
}

/// The Cornell box with animation "dolly": the camera (node 1) moves LINEARly from (0, 0, 3.4) at
/// 0 s to (0.5, 0, 3.0) at 1 s. Its keys live in a second, external buffer.
fn animated_cornell(dir: &Path) -> PathBuf {
    animated_cornell_with(dir, false)
}

/// [`animated_cornell`]; with `box_moves`, the box (node 0) also slides by (0.05, 0.02, 0) over
/// the second, so its triangles move.
fn animated_cornell_with(dir: &Path, box_moves: bool) -> PathBuf {
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cornell()).unwrap()).unwrap();
    let mut bin = Vec::new();
    for v in [
        0.0f32, 1.0, 0.0, 0.0, 3.4, 0.5, 0.0, 3.0, 0.0, 0.0, 0.0, 0.05, 0.02, 0.0,
    ] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(dir.join("anim.bin"), &bin).unwrap();
    let buffer = doc["buffers"].as_array().unwrap().len();
    doc["buffers"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"byteLength": 56, "uri": "anim.bin"}));
    let views = doc["bufferViews"].as_array_mut().unwrap();
    let v0 = views.len();
    views.push(serde_json::json!({"buffer": buffer, "byteOffset": 0, "byteLength": 8}));
    views.push(serde_json::json!({"buffer": buffer, "byteOffset": 8, "byteLength": 24}));
    views.push(serde_json::json!({"buffer": buffer, "byteOffset": 32, "byteLength": 24}));
    let accs = doc["accessors"].as_array_mut().unwrap();
    let a0 = accs.len();
    accs.push(
        serde_json::json!({"bufferView": v0, "componentType": 5126, "count": 2,
        "type": "SCALAR", "min": [0.0], "max": [1.0]}),
    );
    accs.push(
        serde_json::json!({"bufferView": v0 + 1, "componentType": 5126, "count": 2,
        "type": "VEC3"}),
    );
    accs.push(
        serde_json::json!({"bufferView": v0 + 2, "componentType": 5126, "count": 2,
        "type": "VEC3"}),
    );
    doc["animations"] = serde_json::json!([{"name": "dolly",
        "samplers": [{"input": a0, "output": a0 + 1, "interpolation": "LINEAR"},
                     {"input": a0, "output": a0 + 2, "interpolation": "LINEAR"}],
        "channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}}]}]);
    if box_moves {
        doc["animations"][0]["channels"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"sampler": 1, "target": {"node": 0, "path": "translation"}}));
    }
    let path = dir.join("dolly.gltf");
    std::fs::write(&path, serde_json::to_string(&doc).unwrap()).unwrap();
    path
}

fn run(scene: &Path, args: &[&str]) -> Output {
    bin()
        .arg(scene)
        .args([
            "--width",
            "8",
            "--height",
            "6",
            "--spp",
            "1",
            "--threads",
            "2",
        ])
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn fails_with(o: &Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    let last = stderr.lines().last().unwrap_or("");
    assert!(
        last.starts_with("error:") && last.contains(needle),
        "{stderr}"
    );
}

#[test]
fn a_sequence_writes_one_file_per_frame_and_a_frame_alone_matches_it() {
    let dir = tempfile::tempdir().unwrap();
    let scene = animated_cornell(dir.path());
    let d = |n: &str| dir.path().join(n);
    let pattern = d("seq_##.exr");
    let stdout = ok(&run(
        &scene,
        &[
            "--frames",
            "0..2",
            "--fps",
            "2",
            "-o",
            pattern.to_str().unwrap(),
        ],
    ));
    assert!(stdout.contains("3 frames"), "{stdout}");
    let frames: Vec<Vec<u8>> = ["seq_00.exr", "seq_01.exr", "seq_02.exr"]
        .iter()
        .map(|n| std::fs::read(d(n)).unwrap())
        .collect();
    // At 2 fps, frame 1 is t = 0.5 s (halfway), frame 2 is t = 1 s (the last key).
    assert_ne!(frames[0], frames[1]);
    assert_ne!(frames[1], frames[2]);
    // Each file records its frame; a re-run with --skip-complete finds all three done.
    let (info, _) = tracer::image_io::read_exr_part(&d("seq_01.exr")).unwrap();
    assert_eq!(info.frame, Some(1));
    let again = ok(&run(
        &scene,
        &[
            "--frames",
            "0..2",
            "--fps",
            "2",
            "--skip-complete",
            "-o",
            pattern.to_str().unwrap(),
        ],
    ));
    assert_eq!(again.matches("already complete").count(), 3, "{again}");
    // One frame rendered on its own (as a farm task would) is the same file.
    let one = d("one.exr");
    ok(&run(
        &scene,
        &["--frame", "1", "--fps", "2", "-o", one.to_str().unwrap()],
    ));
    assert_eq!(std::fs::read(&one).unwrap(), frames[1]);
    // Past the last key the pose holds: frame 5 at 2 fps (2.5 s) equals frame 2 (1 s).
    let late = d("late.exr");
    ok(&run(
        &scene,
        &[
            "--frame",
            "5",
            "--fps",
            "2",
            "--animation",
            "0",
            "-o",
            late.to_str().unwrap(),
        ],
    ));
    // (--animation is a setting the file records, so compare pixels, not bytes.)
    let pixels = |p: &Path| tracer::image_io::read_exr_part(p).unwrap().1.pixels;
    assert_eq!(pixels(&late), pixels(&d("seq_02.exr")));
    // A sequence without a # run gets _#### added.
    let plain = d("plain.png");
    ok(&run(
        &scene,
        &["--frames", "3..4", "-o", plain.to_str().unwrap()],
    ));
    assert!(d("plain_0003.png").is_file() && d("plain_0004.png").is_file());
    assert!(!plain.exists());
}

/// With `--bvh-update rebuild` every frame's BVH is built as a single-frame run builds it: a
/// sequence in which triangles move writes the files `--frame F` runs write, byte for byte.
#[test]
fn a_rebuilt_sequence_equals_single_frame_runs_when_geometry_moves() {
    let dir = tempfile::tempdir().unwrap();
    let scene = animated_cornell_with(dir.path(), true);
    let d = |n: &str| dir.path().join(n);
    let pattern = d("mv_#.exr");
    let stdout = ok(&run(
        &scene,
        &[
            "--frames",
            "0..2",
            "--fps",
            "2",
            "--bvh-update",
            "rebuild",
            "-o",
            pattern.to_str().unwrap(),
        ],
    ));
    assert!(stdout.contains("by Rebuild"), "{stdout}");
    let seq: Vec<Vec<u8>> = (0..3)
        .map(|f| std::fs::read(d(&format!("mv_{f}.exr"))).unwrap())
        .collect();
    assert_ne!(seq[0], seq[2], "the box moved");
    for (f, want) in seq.iter().enumerate() {
        let one = d(&format!("one_{f}.exr"));
        ok(&run(
            &scene,
            &[
                "--frame",
                &f.to_string(),
                "--fps",
                "2",
                "-o",
                one.to_str().unwrap(),
            ],
        ));
        assert!(
            &std::fs::read(&one).unwrap() == want,
            "frame {f} differs from its own run"
        );
    }
}

#[test]
fn animation_options_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let scene = animated_cornell(dir.path());
    let out = dir.path().join("x.png");
    let out = out.to_str().unwrap();
    fails_with(
        &run(&scene, &["--frame", "0", "--animation", "walk", "-o", out]),
        "no such animation; animations in the file: 0 (dolly)",
    );
    fails_with(
        &run(&cornell(), &["--frame", "0", "--animation", "0", "-o", out]),
        "has no animations",
    );
    fails_with(
        &run(&scene, &["--animation", "0", "-o", out]),
        "--frame F or --frames A..B",
    );
    // No --frame: the rest pose, with a note saying how to animate.
    let o = run(&scene, &["-o", out]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("rest pose"));
}
