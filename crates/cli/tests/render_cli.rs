//! The `btf-trace` binary's render command: output files, the summary line, and `error:` lines
//! with exit status 2 on bad input.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_btf-trace"))
}

fn cornell() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/cornell/cornell.gltf")
}

#[test]
fn renders_png_and_exr_with_a_summary_line() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["c.png", "c.exr"] {
        let out = dir.path().join(name);
        let o = bin()
            .arg(cornell())
            .args([
                "--width",
                "16",
                "--height",
                "12",
                "--spp",
                "2",
                "--threads",
                "2",
                "-o",
            ])
            .arg(&out)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            stdout.contains("rays/s") && stdout.contains("samples/s") && stdout.contains("16x12"),
            "{stdout}"
        );
        assert!(out.is_file());
    }
    let img = exr::prelude::read_first_rgba_layer_from_file(
        dir.path().join("c.exr"),
        |res, _| vec![0f32; res.width() * res.height()],
        |px, pos, (r, _g, _b, _a): (f32, f32, f32, f32)| px[pos.y() * 16 + pos.x()] = r,
    )
    .unwrap();
    assert_eq!(img.layer_data.size.width(), 16);
    assert!(img.layer_data.channel_data.pixels.iter().any(|&r| r > 0.0));
    // Only the two images: no temporary files left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

fn fails_with(args: &[&str], needle: &str) {
    let o = bin().args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
    let last = stderr.lines().last().unwrap_or("");
    assert!(
        last.starts_with("error:") && last.contains(needle),
        "{args:?}: {stderr}"
    );
}

#[test]
fn bad_input_exits_2_with_one_error_line() {
    let dir = tempfile::tempdir().unwrap();
    let c = cornell();
    let c = c.to_str().unwrap();
    fails_with(&["/no/such/scene.gltf"], "/no/such/scene.gltf");
    fails_with(&[c, "-o", "x.bmp"], "x.bmp");
    fails_with(
        &[
            c,
            "--camera",
            "nope",
            "-o",
            dir.path().join("a.png").to_str().unwrap(),
        ],
        "front",
    );
    fails_with(&[c, "--env", "1,2"], "--env 1,2");
    fails_with(&[c, "--env", "missing.exr"], "missing.exr");
    let garbage = dir.path().join("bad.gltf");
    std::fs::write(&garbage, "{ not json").unwrap();
    fails_with(&[garbage.to_str().unwrap()], "bad.gltf");
}
