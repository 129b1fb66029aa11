//! `--progress json` lines (DESIGN §8) and per-material BTF parameters in glTF `extras`
//! (DESIGN §9): they change the render as their flags do, and the flags win over them.

use btf_trace_tests::{Plane, Scratch, btf_trace_bin};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Command;

fn fabric() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/btf/fabric")
}

/// Renders `scene` with `--progress json`; returns (exit code, JSON events, stderr, pixels).
fn render(scene: &Path, out: &Path, flags: &[&str]) -> (i32, Vec<Value>, String, Vec<f32>) {
    let o = Command::new(btf_trace_bin())
        .arg(scene)
        .args([
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "2",
            "--progress",
            "json",
            "-o",
        ])
        .arg(out)
        .args(flags)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    let events = stderr
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}")))
        .collect();
    let px = if out.exists() {
        let (_, _, px) = tracer::image_io::read_exr_rgb(out).unwrap();
        px.iter().flat_map(|p| p.to_array()).collect()
    } else {
        Vec::new()
    };
    (o.status.code().unwrap_or(-1), events, stderr, px)
}

fn scene_with(tmp: &Scratch, name: &str, extras: Value) -> PathBuf {
    let dir = tmp.join(name);
    std::fs::create_dir_all(&dir).unwrap();
    Plane {
        material_extras: Some(extras),
        light_dir: [0.3, 0.8, 0.52],
        ..Plane::default()
    }
    .write(&dir)
}

fn differ(a: &[f32], b: &[f32]) -> bool {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).any(|(x, y)| (x - y).abs() > 1e-4)
}

#[test]
fn progress_json_lines() {
    let tmp = Scratch::new("progress-json");
    let scene = scene_with(&tmp, "a", json!({"btf": fabric()}));
    let (code, events, stderr, _) = render(&scene, &tmp.join("a.exr"), &[]);
    assert_eq!(code, 0, "{stderr}");
    let kinds: Vec<&str> = events
        .iter()
        .map(|e| e["event"].as_str().unwrap())
        .collect();
    assert_eq!(kinds.first(), Some(&"start"), "{stderr}");
    assert_eq!(kinds.last(), Some(&"done"), "{stderr}");
    let total = events[0]["total"].as_u64().unwrap();
    assert_eq!(total, 16 * 16 * 2);
    let fractions: Vec<f64> = events
        .iter()
        .filter(|e| e["event"] == "progress")
        .map(|e| e["fraction"].as_f64().unwrap())
        .collect();
    assert!(fractions.windows(2).all(|w| w[0] <= w[1]), "{fractions:?}");
    assert_eq!(fractions.last(), Some(&1.0));
    let done = events.last().unwrap();
    assert_eq!(done["interrupted"], false);
    assert_eq!(done["samples"].as_u64(), Some(total));
    assert!(done["btf"][0]["lookups"].as_u64().unwrap() > 0);
}

#[test]
fn extras_parameters_and_flag_precedence() {
    let tmp = Scratch::new("extras-params");
    let f = fabric();
    let base = scene_with(&tmp, "base", json!({"btf": f, "btf_tiles": 2}));
    let tiles0 = scene_with(&tmp, "t0", json!({"btf": f, "btf_tiles": 0}));
    let (_, _, e, px2) = render(&base, &tmp.join("base.exr"), &[]);
    assert!(!px2.is_empty(), "{e}");
    let (_, _, _, px0) = render(&tiles0, &tmp.join("t0.exr"), &[]);
    assert!(differ(&px0, &px2), "btf_tiles 0 and 2 gave the same image");
    // The flag wins over extras: the same image as the extras that say so.
    let (_, _, _, flagged) = render(&base, &tmp.join("flag.exr"), &["--btf-tiles", "0"]);
    assert!(!differ(&flagged, &px0));
    // Preview reads no slice.
    let preview = scene_with(&tmp, "p", json!({"btf": f, "btf_preview": true}));
    let (_, ev, _, _) = render(&preview, &tmp.join("p.exr"), &[]);
    assert_eq!(ev.last().unwrap()["btf"][0]["lookups"], 0);
    // Own and shared budgets.
    let own = scene_with(&tmp, "c", json!({"btf": f, "btf_cache": "40M"}));
    let (_, ev, _, _) = render(&own, &tmp.join("c.exr"), &[]);
    assert_eq!(ev.last().unwrap()["btf"][0]["budget"], 40u64 << 20);
    let (_, ev, _, _) = render(&own, &tmp.join("c2.exr"), &["--btf-cache", "24M"]);
    assert_eq!(ev.last().unwrap()["btf"][0]["budget"], 24u64 << 20);
}

#[test]
fn bad_extras_are_one_error_line() {
    let tmp = Scratch::new("extras-bad");
    for (name, extras, key) in [
        (
            "typo",
            json!({"btf": fabric(), "btf_tile": 2}),
            "extras.btf_tile",
        ),
        (
            "range",
            json!({"btf": fabric(), "btf_tiles": 9}),
            "extras.btf_tiles",
        ),
        (
            "kind",
            json!({"btf": fabric(), "btf_interp": "cubic"}),
            "extras.btf_interp",
        ),
    ] {
        let scene = scene_with(&tmp, name, extras);
        let (code, _, stderr, _) = render(&scene, &tmp.join(&format!("{name}.exr")), &[]);
        assert_eq!(code, 2, "{stderr}");
        let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
        assert_eq!(errors.len(), 1, "{stderr}");
        assert!(
            errors[0].contains(key) && errors[0].contains("cloth"),
            "{stderr}"
        );
        assert!(!tmp.join(&format!("{name}.exr")).exists());
    }
}
