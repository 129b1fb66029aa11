//! Every glTF sample model in `../shared/gltf-samples/` (Khronos sample models, every container
//! variant) loads and renders a small image; a few per-model facts are checked against the
//! folder's README (triangle counts as drawn, cameras, tangents, extensions).

mod common;

use std::path::{Path, PathBuf};
use tracer::env::Environment;
use tracer::{RenderSettings, render};

fn samples_dir() -> Option<PathBuf> {
    let d = common::workspace_root().join("../shared/gltf-samples");
    d.is_dir().then_some(d)
}

fn scene_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if matches!(p.extension().and_then(|e| e.to_str()), Some("gltf" | "glb")) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_sample_loads_and_renders() {
    let Some(dir) = samples_dir() else {
        println!("NOTICE: ../shared/gltf-samples not found; glTF sample test skipped");
        return;
    };
    let files = scene_files(&dir);
    assert!(
        files.len() >= 9,
        "expected the sample models, found {files:?}"
    );
    for f in &files {
        let scene = tracer::loader::load_gltf(f).unwrap_or_else(|e| panic!("{e}"));
        assert!(!scene.triangles.is_empty(), "{}: no triangles", f.display());
        let settings = RenderSettings {
            width: 16,
            height: 12,
            spp: 1,
            max_depth: 2,
            environment: Environment::Constant(glam::Vec3::ONE),
            ..RenderSettings::default()
        };
        let r = render(&scene, &settings, &|_, _| {})
            .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(
            r.film
                .pixels
                .iter()
                .all(|p| p.is_finite() && p.min_element() >= 0.0),
            "{}",
            f.display()
        );
        assert!(
            r.film.mean().max_element() > 0.0,
            "{}: black image",
            f.display()
        );
        println!(
            "{}: {} triangles, {} warnings",
            f.display(),
            scene.triangles.len(),
            scene.warnings.len()
        );
    }
}

fn load(rel: &str) -> Option<tracer::Scene> {
    let p = samples_dir()?.join(rel);
    Some(tracer::loader::load_gltf(&p).unwrap_or_else(|e| panic!("{e}")))
}

#[test]
fn sample_facts_match_the_readme() {
    let Some(truck) = load("CesiumMilkTruck/glTF/CesiumMilkTruck.gltf") else {
        println!("NOTICE: ../shared/gltf-samples not found; skipped");
        return;
    };
    // The wheel mesh is instanced on two nodes: 3,624 triangles as drawn.
    assert_eq!(truck.triangles.len(), 3624);
    let duck = load("Duck/glTF-Binary/Duck.glb").unwrap();
    assert_eq!(duck.triangles.len(), 4212);
    assert_eq!(duck.cameras.len(), 1);
    let cams = load("Cameras/glTF/Cameras.gltf").unwrap();
    assert_eq!(cams.cameras.len(), 2);
    assert!(matches!(
        cams.cameras[0].projection,
        tracer::camera::Projection::Perspective { .. }
    ));
    assert!(matches!(
        cams.cameras[1].projection,
        tracer::camera::Projection::Orthographic { .. }
    ));
    let ntm = load("NormalTangentMirrorTest/glTF-Binary/NormalTangentMirrorTest.glb").unwrap();
    let mirrored = ntm.vertices.iter().filter(|v| v.tangent.w < 0.0).count();
    assert_eq!(mirrored, 80, "vertices with tangent.w = −1");
    // SheenChair requires KHR_texture_transform and has a normal map without tangents.
    let chair = load("SheenChair/glTF/SheenChair.gltf").unwrap();
    assert_eq!(chair.triangles.len(), 39_936);
    assert!(
        chair
            .warnings
            .iter()
            .any(|w| w.contains("tangents generated")),
        "{:?}",
        chair.warnings
    );
    // Box: same triangles from the three containers.
    for v in [
        "Box/glTF/Box.gltf",
        "Box/glTF-Embedded/Box.gltf",
        "Box/glTF-Binary/Box.glb",
    ] {
        let b = load(v).unwrap();
        assert_eq!(b.triangles.len(), 12, "{v}");
        // The root matrix turns Z-up into Y-up: the unit box stays within ±0.5 on every axis.
        let (lo, hi) = b.bounds().unwrap();
        assert!(
            (hi - lo - glam::Vec3::ONE).abs().max_element() < 1e-5,
            "{v}: {lo} {hi}"
        );
    }
}
