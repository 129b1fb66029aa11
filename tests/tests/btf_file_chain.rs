//! The whole chain for a Bonn `.btf` file, through the `btf-trace` binary: a flat plane under an
//! orthographic camera, a directional light at a measured (light, view) pair, no synthesis
//! (`--btf-tiles 0`): every pixel is the file's own decode of that pair at the pixel's texel
//! times the irradiance. For colour models RGB and two logarithmic ones, for both layouts of U;
//! a file whose data include cos θ_l (flag 1) renders the same image as one that does not
//! (flag 0) with the cosine taken out of its factors; and glTF extras may name the file.

#[path = "../../crates/btf/tests/common/bonn.rs"]
mod bonn;

use bonn::{Spec, build};
use btf::SliceSource;
use btf_trace_tests::{Plane, Scratch, btf_trace_bin};
use glam::Vec3;
use std::path::Path;
use std::process::Command;

const N: u32 = 16;

/// Rings θ = 0, 30° (6 azimuths), 60° (12 azimuths, stored in [−180°, 180°) as btflib does),
/// for lights and views alike.
fn dome() -> Vec<(f32, f32)> {
    let mut d = vec![(0.0f32, 0.0f32)];
    for (theta, n) in [(30.0f32, 6), (60.0, 12)] {
        for i in 0..n {
            let mut phi = 360.0 * i as f32 / n as f32;
            if phi >= 180.0 {
                phi -= 360.0;
            }
            d.push((theta.to_radians(), phi.to_radians()));
        }
    }
    d
}

fn spec(model: i32, swapped: bool, cosine_flag: bool, scale_angular_by_cos: bool) -> Spec {
    Spec {
        lights: dome(),
        views: dome(),
        width: N,
        height: N,
        scalar: 4,
        model,
        swapped,
        cosine_flag,
        scale_angular_by_cos,
        seed: 7 + model as u64,
        ..Spec::default()
    }
}

/// World direction toward the light for Bonn angles on the fixture plane (t_u = +x, t_v = +z,
/// n = +y): s_u = −sin θ cos φ, s_v = sin θ sin φ (DESIGN.md §2).
fn bonn_to_world(theta_deg: f32, phi_deg: f32) -> [f32; 3] {
    let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
    [-t.sin() * p.cos(), t.cos(), t.sin() * p.sin()]
}

fn render(scene: &Path, btf: Option<&Path>, out: &Path) -> Vec<Vec3> {
    let mut cmd = Command::new(btf_trace_bin());
    cmd.arg(scene);
    if let Some(b) = btf {
        cmd.arg("--btf").arg(b);
    }
    let o = cmd
        .args(["--btf-tiles", "0", "--btf-size", "16x16", "--width", "16"])
        .args([
            "--height",
            "16",
            "--spp",
            "1",
            "--max-depth",
            "1",
            "--env",
            "0",
        ])
        .args(["--no-pixel-jitter", "-o"])
        .arg(out)
        .output()
        .expect("run btf-trace");
    assert!(
        o.status.success(),
        "btf-trace failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("factors:") && stdout.contains("no cache"),
        "{stdout}"
    );
    let (w, h, px) = tracer::image_io::read_exr_rgb(out).expect("read render");
    assert_eq!((w, h), (N as usize, N as usize));
    px
}

const THETA: f32 = 60.0;
const PHI: f32 = 30.0;
const IRRADIANCE: f32 = 2.5;

/// Worst relative error of the render against the file's decode of (light at θ, φ; frontal view).
fn worst_error(file: &Path, px: &[Vec3]) -> f32 {
    let f = btf::Ubo2014File::open(file).unwrap();
    let light = f.lights().index_of(THETA, PHI).expect("measured light") as u32;
    let view = f.views().index_of(0.0, 0.0).unwrap() as u32;
    let mut worst = 0.0f32;
    for row in 0..N {
        for col in 0..N {
            let want = Vec3::from(f.factors().texel(light, view, col, row)) * IRRADIANCE;
            let got = px[(row * N + col) as usize];
            // Relative, floored at 1 % of full scale (values may be near zero or negative).
            let err = (got - want).abs().max_element() / want.abs().max_element().max(1e-2);
            worst = worst.max(err);
        }
    }
    worst
}

#[test]
fn measured_pair_reproduces_the_files_decode() {
    let tmp = Scratch::new("btf-file-chain");
    let scene = Plane {
        light_dir: bonn_to_world(THETA, PHI),
        irradiance: IRRADIANCE,
        ..Plane::default()
    }
    .write(tmp.path());
    // RGB, Ylog_UV, Ylog_UdivY_VdivY; U angular and U spatial.
    for (model, swapped) in [(0, false), (0, true), (9, false), (11, true)] {
        let file = tmp.join(&format!("m{model}-{swapped}.btf"));
        std::fs::write(&file, build(&spec(model, swapped, false, false)).bytes).unwrap();
        let px = render(&scene, Some(&file), &tmp.join("out.exr"));
        let worst = worst_error(&file, &px);
        assert!(
            worst < 1e-3,
            "colour model {model}, U spatial {swapped}: worst relative error {worst}"
        );
    }
}

/// synth → `btf-trace compress` → render: the compressed file of a synthetic dataset, in both
/// colour models `compress` offers (rgb = model 0, ylog = model 11), renders its own decode.
#[test]
fn compressed_synth_dataset_renders_its_own_decode() {
    let tmp = Scratch::new("btf-file-compressed");
    let data = tmp.join("fabric");
    btf::measure(
        &data,
        &btf::GonioOptions {
            material: btf::ProceduralMaterial::Fabric,
            size: N,
            lights: btf::DirectionSpec::coarse(),
            views: btf::DirectionSpec::coarse(),
            format: btf::FileKind::Png,
            seed: 3,
            exposure: 2.0,
            write_manifest: true,
        },
    )
    .expect("measure dataset");
    let scene = Plane {
        light_dir: bonn_to_world(THETA, PHI),
        irradiance: IRRADIANCE,
        ..Plane::default()
    }
    .write(tmp.path());
    for model in ["rgb", "ylog"] {
        let file = tmp.join(&format!("fabric-{model}.btf"));
        let o = Command::new(btf_trace_bin())
            .arg("compress")
            .arg(&data)
            .arg("-o")
            .arg(&file)
            .args(["--components", "8", "--color-model", model])
            .output()
            .expect("run btf-trace compress");
        assert!(
            o.status.success(),
            "compress failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let f = btf::Ubo2014File::open(&file).unwrap();
        assert_eq!(f.factors().components(), [8; 3]);
        assert_eq!(
            f.factors().color_model().code(),
            if model == "rgb" { 0 } else { 11 }
        );
        let px = render(&scene, Some(&file), &tmp.join("out.exr"));
        let worst = worst_error(&file, &px);
        assert!(
            worst < 1e-3,
            "--color-model {model}: worst relative error {worst}"
        );
    }
}

#[test]
fn cosine_flag_zero_and_one_give_the_same_image() {
    let tmp = Scratch::new("btf-file-cosine");
    let scene = Plane {
        light_dir: bonn_to_world(THETA, PHI),
        irradiance: IRRADIANCE,
        ..Plane::default()
    }
    .write(tmp.path());
    let flag0 = tmp.join("flag0.btf");
    let flag1 = tmp.join("flag1.btf");
    std::fs::write(&flag0, build(&spec(0, false, false, false)).bytes).unwrap();
    std::fs::write(&flag1, build(&spec(0, false, true, true)).bytes).unwrap();
    let a = render(&scene, Some(&flag0), &tmp.join("a.exr"));
    let b = render(&scene, Some(&flag1), &tmp.join("b.exr"));
    assert!(worst_error(&flag0, &a) < 1e-3);
    let scale = a.iter().map(|p| p.abs().max_element()).fold(0.0, f32::max);
    let diff = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max);
    assert!(scale > 0.1, "a dark image proves nothing ({scale})");
    assert!(
        diff <= 1e-5 * scale,
        "flag 0 and flag 1 differ by {diff} (scale {scale})"
    );
}

#[test]
fn gltf_extras_name_a_btf_file() {
    let tmp = Scratch::new("btf-file-extras");
    let file = tmp.join("cloth.btf");
    std::fs::write(&file, build(&spec(0, false, true, false)).bytes).unwrap();
    let scene = Plane {
        light_dir: bonn_to_world(THETA, PHI),
        irradiance: IRRADIANCE,
        material_extras: Some(serde_json::json!({"btf": "cloth.btf"})),
        ..Plane::default()
    }
    .write(tmp.path());
    let px = render(&scene, None, &tmp.join("out.exr"));
    assert!(worst_error(&file, &px) < 1e-3);
}

/// `info` reports the factorisation; a truncated file is one `error:` line and exit 2.
#[test]
fn info_reports_the_factors_and_bad_files_exit_2() {
    let tmp = Scratch::new("btf-file-info");
    let file = tmp.join("m.btf");
    let bytes = build(&spec(11, false, false, false)).bytes;
    std::fs::write(&file, &bytes).unwrap();
    let o = Command::new(btf_trace_bin())
        .arg("info")
        .arg(&file)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for want in [
        "UBO2014 DFMF",
        "K = 3 / 2 / 4",
        "colour model 11 (Ylog_UdivY_VdivY)",
        "flag 0",
        "--btf-cache does not apply",
    ] {
        assert!(out.contains(want), "missing \"{want}\" in:\n{out}");
    }
    std::fs::write(&file, &bytes[..bytes.len() / 2]).unwrap();
    let o = Command::new(btf_trace_bin())
        .arg("info")
        .arg(&file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with("error: ") && err.contains("m.btf") && err.contains("truncated"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}
