//! The bad-input table (issue 6): each malformed input must give exit status 2 and a one-line
//! `error:` naming the culprit, never a panic, and must leave the output folder as it was — an
//! earlier good image at the output path stays byte for byte. Inputs that are odd but renderable
//! (zero-area or zero-UV-area triangles) warn and render.

use btf::{DirectionSpec, FileKind, GonioOptions, ProceduralMaterial};
use btf_trace_tests::{Plane, Scratch, btf_trace_bin, dataset_slices as slices};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

/// What a case expects.
enum Expect {
    /// Exit 2; stderr names every string; the output folder is unchanged.
    Error(Vec<String>),
    /// Exit 0; stderr warns naming every string; the output was written.
    WarnAndRender(Vec<String>),
}

struct Case {
    name: &'static str,
    args: Vec<OsString>,
    /// Where the render would write (a sentinel "earlier good output" is put there when its
    /// folder exists).
    output: PathBuf,
    expect: Expect,
}

fn os(v: &[&str]) -> Vec<OsString> {
    v.iter().map(OsString::from).collect()
}

fn p(path: &Path) -> OsString {
    path.as_os_str().to_owned()
}

/// A small PNG dataset (16², rings 0/30/60°).
fn dataset(dir: &Path, format: FileKind) {
    let opts = GonioOptions {
        material: ProceduralMaterial::Corduroy,
        size: 16,
        lights: DirectionSpec::coarse(),
        views: DirectionSpec::coarse(),
        format,
        seed: 5,
        exposure: 1.0,
        write_manifest: true,
    };
    btf::measure(dir, &opts).expect("measure");
}

/// A copy of `src` without its manifest (so the slice files themselves are read and checked).
fn copy_dataset(src: &Path, dst: &Path) {
    for f in slices(src) {
        let rel = f.strip_prefix(src).unwrap();
        let to = dst.join(rel);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(&f, &to).unwrap();
    }
}

fn listing(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .filter(|e| e.path().is_file())
                .map(|e| (e.path(), std::fs::read(e.path()).unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn malformed_inputs_fail_cleanly() {
    let tmp = Scratch::new("errors");
    let out_dir = tmp.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let out = out_dir.join("render.png");

    // Scenes.
    let mk_scene = |name: &str, plane: Plane| -> PathBuf {
        let d = tmp.join(name);
        std::fs::create_dir_all(&d).unwrap();
        plane.write(&d)
    };
    let good = mk_scene("good", Plane::default());
    let no_uv = mk_scene(
        "no_uv",
        Plane {
            uvs: false,
            ..Plane::default()
        },
    );
    let nan = mk_scene(
        "nan",
        Plane {
            nan_position: true,
            ..Plane::default()
        },
    );
    let bad_index = mk_scene(
        "bad_index",
        Plane {
            index_out_of_range: true,
            ..Plane::default()
        },
    );
    let draco = mk_scene(
        "draco",
        Plane {
            required_extensions: vec!["KHR_draco_mesh_compression".into()],
            ..Plane::default()
        },
    );
    let missing_bin = mk_scene(
        "missing_bin",
        Plane {
            missing_buffer: true,
            ..Plane::default()
        },
    );
    let zero_area = mk_scene(
        "zero_area",
        Plane {
            degenerate_triangle: true,
            ..Plane::default()
        },
    );
    let zero_uv = mk_scene(
        "zero_uv",
        Plane {
            degenerate_uvs: true,
            ..Plane::default()
        },
    );
    let bad_json = tmp.join("bad.gltf");
    std::fs::write(
        &bad_json,
        b"{\"asset\": {\"version\": \"2.0\"}, \"scenes\": [ ",
    )
    .unwrap();
    let truncated_glb = tmp.join("truncated.glb");
    {
        // A valid GLB header announcing more bytes than the file has.
        let json = br#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[]}],"scene":0}  "#;
        let mut b = Vec::new();
        b.extend_from_slice(b"glTF");
        b.extend_from_slice(&2u32.to_le_bytes());
        b.extend_from_slice(&(12u32 + 8 + json.len() as u32 + 4096).to_le_bytes());
        b.extend_from_slice(&(json.len() as u32).to_le_bytes());
        b.extend_from_slice(b"JSON");
        b.extend_from_slice(&json[..json.len() / 2]);
        std::fs::write(&truncated_glb, b).unwrap();
    }

    // Datasets.
    let data = tmp.join("data");
    dataset(&data, FileKind::Png);
    let no_slices = tmp.join("no_slices");
    std::fs::create_dir_all(&no_slices).unwrap();
    std::fs::write(no_slices.join("README.txt"), b"photos go here").unwrap();
    std::fs::write(no_slices.join("holiday.png"), b"not a slice").unwrap();
    let missing_pair = tmp.join("missing_pair");
    copy_dataset(&data, &missing_pair);
    let victim = slices(&missing_pair)[7].clone();
    std::fs::remove_file(&victim).unwrap();
    let victim_name = victim.file_stem().unwrap().to_string_lossy().into_owned();
    let wrong_size = tmp.join("wrong_size");
    copy_dataset(&data, &wrong_size);
    let odd = slices(&wrong_size)[3].clone();
    image::RgbImage::new(8, 8).save(&odd).unwrap();
    let corrupt_jpeg = tmp.join("corrupt_jpeg");
    {
        let jpg = tmp.join("jpg_src");
        dataset(&jpg, FileKind::Jpeg);
        copy_dataset(&jpg, &corrupt_jpeg);
    }
    let bad_jpeg = slices(&corrupt_jpeg)[5].clone();
    std::fs::write(
        &bad_jpeg,
        b"\xFF\xD8\xFF\xE0 this is not the rest of a JPEG",
    )
    .unwrap();
    let truncated_png = tmp.join("truncated_png");
    copy_dataset(&data, &truncated_png);
    let cut = slices(&truncated_png)[9].clone();
    let bytes = std::fs::read(&cut).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let nan_exr = tmp.join("nan_exr");
    {
        let exr_src = tmp.join("exr_src");
        dataset(&exr_src, FileKind::Exr);
        copy_dataset(&exr_src, &nan_exr);
    }
    let poisoned = slices(&nan_exr)[4].clone();
    exr::prelude::write_rgb_file(&poisoned, 16, 16, |x, y| {
        if (x, y) == (3, 4) {
            (f32::NAN, -1.0, 0.5)
        } else {
            (0.1, 0.1, 0.1)
        }
    })
    .unwrap();

    let case = |name: &'static str, args: Vec<OsString>, output: &Path, expect: Expect| Case {
        name,
        args,
        output: output.to_path_buf(),
        expect,
    };
    let with = |scene: &Path, extra: &[&str]| -> Vec<OsString> {
        let mut v = vec![p(scene)];
        v.extend(os(&btf_trace_tests::SMALL_RENDER));
        v.extend(os(extra));
        v.push("-o".into());
        v.push(p(&out));
        v
    };
    let with_btf = |scene: &Path, dir: &Path, extra: &[&str]| -> Vec<OsString> {
        let mut v = with(scene, extra);
        v.push("--btf".into());
        v.push(p(dir));
        v.extend(os(&["--btf-tiles", "0"]));
        v
    };
    let err = |v: &[&str]| Expect::Error(v.iter().map(|s| s.to_string()).collect());
    let s = |path: &Path| path.to_string_lossy().into_owned();
    let ds = |path: &Path| path.file_name().unwrap().to_string_lossy().into_owned();

    let cases = vec![
        case(
            "missing scene",
            with(&tmp.join("nope.gltf"), &[]),
            &out,
            err(&["nope.gltf"]),
        ),
        case(
            "invalid JSON",
            with(&bad_json, &[]),
            &out,
            err(&["bad.gltf"]),
        ),
        case(
            "truncated .glb",
            with(&truncated_glb, &[]),
            &out,
            err(&["truncated.glb"]),
        ),
        case(
            "buffer URI that does not exist",
            with(&missing_bin, &[]),
            &out,
            err(&["missing.bin"]),
        ),
        case(
            "required unsupported extension",
            with(&draco, &[]),
            &out,
            err(&["KHR_draco_mesh_compression", "scene.gltf"]),
        ),
        case(
            "indices out of range",
            with(&bad_index, &[]),
            &out,
            err(&["plane_mesh", "1000"]),
        ),
        case(
            "NaN positions",
            with(&nan, &[]),
            &out,
            err(&["plane_mesh", "non-finite"]),
        ),
        case(
            "zero-area triangle (warn, render)",
            with(&zero_area, &[]),
            &out,
            Expect::WarnAndRender(vec!["zero-area".into()]),
        ),
        case(
            "degenerate UVs (warn, render)",
            with(&zero_uv, &[]),
            &out,
            Expect::WarnAndRender(vec!["zero-area UVs".into()]),
        ),
        case(
            "BTF material on a mesh without UVs",
            with_btf(&no_uv, &data, &[]),
            &out,
            err(&["plane_mesh", "TEXCOORD_0"]),
        ),
        case(
            "missing dataset folder",
            with_btf(&good, &tmp.join("no_such_btf"), &[]),
            &out,
            err(&["no_such_btf"]),
        ),
        case(
            "folder with no slice names",
            with_btf(&good, &no_slices, &[]),
            &out,
            err(&[&ds(&no_slices)]),
        ),
        case(
            "missing (light, view) pair",
            with_btf(&good, &missing_pair, &[]),
            &out,
            // The file's stem carries a running index; the message names the pair.
            err(&[
                &ds(&missing_pair),
                &victim_name[victim_name.find("tl").unwrap_or(0)..],
            ]),
        ),
        case(
            "slices of different sizes",
            with_btf(&good, &wrong_size, &[]),
            &out,
            err(&[&odd.file_name().unwrap().to_string_lossy()]),
        ),
        case(
            "corrupt JPEG",
            with_btf(&good, &corrupt_jpeg, &[]),
            &out,
            err(&[&bad_jpeg.file_name().unwrap().to_string_lossy()]),
        ),
        case(
            "truncated PNG",
            with_btf(&good, &truncated_png, &[]),
            &out,
            err(&[&cut.file_name().unwrap().to_string_lossy()]),
        ),
        case(
            "EXR slice with NaN and negative values (refused)",
            with_btf(&good, &nan_exr, &[]),
            &out,
            err(&[&poisoned.file_name().unwrap().to_string_lossy(), "NaN"]),
        ),
        case(
            "cache budget below the minimum",
            with_btf(&good, &data, &["--btf-cache", "2K"]),
            &out,
            err(&["--btf-cache", "6912"]),
        ),
        case(
            "--btf NAME=DIR naming no material",
            {
                let mut v = with(&good, &[]);
                v.push("--btf".into());
                v.push(OsString::from(format!("velvet={}", s(&data))));
                v
            },
            &out,
            err(&["velvet", "cloth"]),
        ),
        case(
            "unparsable cache size",
            with_btf(&good, &data, &["--btf-cache", "12Q"]),
            &out,
            err(&["12Q"]),
        ),
        case(
            "zero width",
            with(&good, &["--width", "0"]),
            &out,
            err(&["--width"]),
        ),
        case(
            "absurd resolution",
            {
                let mut v = vec![p(&good)];
                v.extend(os(&["--width", "65536", "--height", "65536", "-o"]));
                v.push(p(&out));
                v
            },
            &out,
            err(&["available"]),
        ),
        case(
            "zero spp",
            with(&good, &["--spp", "0"]),
            &out,
            err(&["--spp"]),
        ),
        case(
            "absurd spp",
            with(&good, &["--spp", "4000000000"]),
            &out,
            err(&["--spp"]),
        ),
        case(
            "output folder that does not exist",
            {
                let mut v = with(&good, &[]);
                v.pop();
                v.push(p(&tmp.join("no_dir").join("x.png")));
                v
            },
            &tmp.join("no_dir").join("x.png"),
            err(&["no_dir"]),
        ),
        case(
            "unknown output extension",
            {
                let mut v = with(&good, &[]);
                v.pop();
                v.push(p(&out_dir.join("render.tiff")));
                v
            },
            &out_dir.join("render.tiff"),
            err(&["render.tiff", ".exr"]),
        ),
        case(
            "output path that is a folder",
            {
                let mut v = with(&good, &[]);
                v.pop();
                let d = out_dir.join("taken.png");
                std::fs::create_dir_all(&d).unwrap();
                v.push(p(&d));
                v
            },
            &out_dir.join("taken.png"),
            err(&["taken.png"]),
        ),
        case(
            "camera that does not exist",
            with(&good, &["--camera", "hero"]),
            &out,
            err(&["hero"]),
        ),
        case(
            "environment map that does not exist",
            with(&good, &["--env", "sky.exr"]),
            &out,
            err(&["sky.exr"]),
        ),
        case(
            "unknown flag",
            with(&good, &["--colour", "red"]),
            &out,
            err(&["--colour"]),
        ),
    ];
    assert!(cases.len() >= 25);

    let mut failures = Vec::new();
    for c in &cases {
        let sentinel = b"an earlier good render";
        let folder = c.output.parent().unwrap();
        let folder_exists = folder.is_dir();
        if folder_exists && !c.output.is_dir() {
            std::fs::write(&c.output, sentinel).unwrap();
        }
        let before = listing(folder);
        let o = Command::new(btf_trace_bin())
            .args(&c.args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        let mut problems = Vec::new();
        if stderr.contains("panicked") || o.status.code() == Some(101) {
            problems.push("panicked".to_string());
        }
        match &c.expect {
            Expect::Error(names) => {
                if o.status.code() != Some(2) {
                    problems.push(format!("exit status {:?}, want 2", o.status.code()));
                }
                let line = stderr
                    .lines()
                    .find(|l| l.starts_with("error:"))
                    .unwrap_or("");
                if line.is_empty() {
                    problems.push("no `error:` line".into());
                }
                for n in names {
                    if !line.contains(n.as_str()) {
                        problems.push(format!("error line does not name {n:?}"));
                    }
                }
                if listing(folder) != before {
                    problems.push("the output folder changed".into());
                }
                if !folder_exists && folder.exists() {
                    problems.push("created the output folder".into());
                }
            }
            Expect::WarnAndRender(names) => {
                if !o.status.success() {
                    problems.push(format!("exit status {:?}, want 0", o.status.code()));
                }
                for n in names {
                    if !stderr
                        .lines()
                        .any(|l| l.starts_with("warning:") && l.contains(n.as_str()))
                    {
                        problems.push(format!("no warning naming {n:?}"));
                    }
                }
                if std::fs::read(&c.output).unwrap_or_default() == sentinel {
                    problems.push("did not write the render".into());
                }
            }
        }
        if !problems.is_empty() {
            failures.push(format!(
                "{}: {}\n    stderr: {}",
                c.name,
                problems.join("; "),
                stderr.trim()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
