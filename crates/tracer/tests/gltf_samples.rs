//! Every glTF sample model in `../shared/gltf-samples/` (Khronos sample models, every container
//! variant) loads and renders a small image; a few per-model facts are checked against the
//! folder's README (triangle counts as drawn, cameras, tangents, extensions).

mod common;

use std::path::{Path, PathBuf};
use tracer::env::Environment;
use tracer::{RenderSettings, render};

/// `../shared/gltf-samples`, or the folder `BTF_TRACE_GLTF_SAMPLES` names (a work tree elsewhere).
fn samples_dir() -> Option<PathBuf> {
    let d = std::env::var_os("BTF_TRACE_GLTF_SAMPLES")
        .map(PathBuf::from)
        .unwrap_or_else(|| common::workspace_root().join("../shared/gltf-samples"));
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
    // SheenChair requires KHR_texture_transform and has normal maps without tangents: MikkTSpace
    // gives their vertices unit tangents orthogonal to the normals.
    let chair = load("SheenChair/glTF/SheenChair.gltf").unwrap();
    assert_eq!(chair.triangles.len(), 39_936);
    let tangents: Vec<_> = chair
        .vertices
        .iter()
        .filter(|v| v.tangent.truncate() != glam::Vec3::ZERO)
        .collect();
    assert!(
        tangents.len() > chair.vertices.len() / 2,
        "{} of {}",
        tangents.len(),
        chair.vertices.len()
    );
    for v in tangents {
        let t = v.tangent.truncate();
        assert!(
            (t.length() - 1.0).abs() < 1e-4 && t.dot(v.n).abs() < 1e-3,
            "{t} at normal {}",
            v.n
        );
    }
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

/// The GLB `bytes` with every TANGENT attribute removed from its JSON chunk (the binary chunk is
/// kept as it is).
fn without_tangents(bytes: &[u8]) -> Vec<u8> {
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    assert_eq!(&bytes[16..20], b"JSON");
    let mut json: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let mut removed = 0;
    for mesh in json["meshes"].as_array_mut().unwrap() {
        for prim in mesh["primitives"].as_array_mut().unwrap() {
            let attributes = prim["attributes"].as_object_mut().unwrap();
            removed += attributes.remove("TANGENT").is_some() as usize;
        }
    }
    assert!(removed > 0, "the sample has no TANGENT to remove");
    let mut text = serde_json::to_vec(&json).unwrap();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let rest = &bytes[20 + json_len..];
    let mut out = Vec::new();
    out.extend_from_slice(&bytes[..8]);
    out.extend_from_slice(&((12 + 8 + text.len() + rest.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(rest);
    out
}

/// NormalTangentMirrorTest supplies its TANGENTs (80 of its 2,770 vertices mirrored). Loaded again
/// with TANGENT removed, the loader's MikkTSpace tangents agree with the supplied ones at every
/// vertex: the same handedness, and directions within a small angle.
#[test]
fn generated_tangents_match_the_supplied_mikktspace_tangents() {
    let Some(dir) = samples_dir() else {
        println!("NOTICE: ../shared/gltf-samples not found; skipped");
        return;
    };
    let path = dir.join("NormalTangentMirrorTest/glTF-Binary/NormalTangentMirrorTest.glb");
    let bytes = std::fs::read(&path).unwrap();
    let supplied = tracer::loader::load_gltf_slice(&bytes, &path).unwrap();
    let generated = tracer::loader::load_gltf_slice(&without_tangents(&bytes), &path).unwrap();
    assert_eq!(supplied.vertices.len(), generated.vertices.len());
    assert!(!supplied.vertices.is_empty());
    let (mut max_deg, mut sum_deg, mut flipped) = (0.0f64, 0.0f64, 0);
    for (a, b) in supplied.vertices.iter().zip(&generated.vertices) {
        let (ta, tb) = (a.tangent.truncate(), b.tangent.truncate());
        assert!((tb.length() - 1.0).abs() < 1e-4, "{}", b.tangent);
        let deg = (ta.dot(tb) as f64).clamp(-1.0, 1.0).acos().to_degrees();
        max_deg = max_deg.max(deg);
        sum_deg += deg;
        flipped += (a.tangent.w != b.tangent.w) as usize;
    }
    let n = supplied.vertices.len();
    println!(
        "NormalTangentMirrorTest: {n} vertices, tangent angle to the supplied ones: max {max_deg:.4}°, \
         mean {:.5}°; handedness differs at {flipped}",
        sum_deg / n as f64
    );
    assert_eq!(
        flipped, 0,
        "handedness differs at {flipped} of {n} vertices"
    );
    assert!(max_deg < 0.1, "max angle {max_deg}°");
}
