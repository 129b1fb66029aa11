//! Loading errors on malformed files, and transforms on a small embedded scene.

use super::*;
use crate::light::PunctualLight;
use glam::Vec3;

#[test]
fn attribute_accessor_out_of_range_is_an_error() {
    // POSITION names accessor 2 of none.
    let json = r#"{"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 2}}]}]}"#;
    let msg = load_gltf_slice(json.as_bytes(), Path::new("acc.gltf"))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("acc.gltf") && msg.contains("accessor 2"),
        "{msg}"
    );
}

#[test]
fn image_without_mime_type_or_source_is_an_error() {
    // A bufferView image without mimeType, and an image with neither uri nor bufferView.
    for image in [r#"{"bufferView": 0}"#, r#"{"name": "nothing"}"#] {
        let json = format!(
            r#"{{"asset": {{"version": "2.0"}}, "scenes": [{{"nodes": []}}],
            "buffers": [{{"byteLength": 4, "uri": "data:application/octet-stream;base64,AAAAAA=="}}],
            "bufferViews": [{{"buffer": 0, "byteLength": 4}}], "images": [{image}]}}"#
        );
        let err = load_gltf_slice(json.as_bytes(), Path::new("img.gltf")).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("img.gltf") && msg.contains("image 0"), "{msg}");
    }
}

/// An image bufferView past the end of its buffer.
#[test]
fn image_view_past_the_buffer_end_is_an_error() {
    let json = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[]}],
        "images":[{"bufferView":0,"mimeType":"image/png"}],
        "bufferViews":[{"buffer":0,"byteOffset":4,"byteLength":8}],
        "buffers":[{"byteLength":8,"uri":"data:application/octet-stream;base64,AAAAAAAAAAA="}]}"#;
    // Validation or our own check may catch it first: either way an error naming the file.
    let msg = load_gltf_slice(json.as_bytes(), Path::new("view.gltf"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("view.gltf"), "{msg}");
}

/// A bufferView byteStride below the element size (10 for a VEC3 FLOAT), which gltf's reader
/// asserts on; a count of zero; an accessor past its view; a view past its buffer.
#[test]
fn accessor_layouts_that_leave_their_data_are_errors() {
    let scene = |accessor: &str, view: &str| {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
            "meshes":[{{"name":"m","primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "accessors":[{accessor}],
            "bufferViews":[{view}],
            "buffers":[{{"byteLength":36,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA"}}]}}"#
        )
    };
    let pos = |count: u32, offset: u32| {
        format!(
            r#"{{"bufferView":0,"byteOffset":{offset},"componentType":5126,"count":{count},"type":"VEC3","min":[0,0,0],"max":[0,0,0]}}"#
        )
    };
    let cases = [
        (
            pos(3, 0),
            r#"{"buffer":0,"byteLength":36,"byteStride":10}"#.to_string(),
            "byteStride of 10",
        ),
        (
            pos(0, 0),
            r#"{"buffer":0,"byteLength":36}"#.to_string(),
            "count of 0",
        ),
        (
            pos(3, 4),
            r#"{"buffer":0,"byteLength":36}"#.to_string(),
            "does not fit",
        ),
        (
            pos(2, 0),
            r#"{"buffer":0,"byteOffset":20,"byteLength":24}"#.to_string(),
            "past the end of buffer 0",
        ),
    ];
    for (accessor, view, want) in cases {
        let json = scene(&accessor, &view);
        let msg = match load_gltf_slice(json.as_bytes(), Path::new("layout.gltf")) {
            Ok(_) => panic!("{want}: loaded"),
            Err(e) => e.to_string(),
        };
        assert!(
            msg.contains("layout.gltf") && msg.contains(want),
            "{want}: {msg}"
        );
    }
}

/// An attribute accessor of a type glTF forbids for it (a VEC2 UNSIGNED_SHORT NORMAL), which
/// gltf's reader asserts on.
#[test]
fn attribute_of_the_wrong_accessor_type_is_an_error() {
    // POSITION is right; NORMAL is VEC2 UNSIGNED_SHORT (48 bytes of zeros serve both).
    let json = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
        "meshes":[{"name":"m","primitives":[{"attributes":{"POSITION":0,"NORMAL":1}}]}],
        "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[0,0,0]},
                     {"bufferView":0,"componentType":5123,"count":3,"type":"VEC2"}],
        "bufferViews":[{"buffer":0,"byteLength":36}],
        "buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA"}]}"#;
    let err = load_gltf_slice(json.as_bytes(), Path::new("typed.gltf")).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("typed.gltf") && msg.contains("VEC3 FLOAT") && msg.contains("mesh m"),
        "{msg}"
    );
}

#[test]
fn glb_header_length_below_header_size_is_an_error() {
    // GLB magic, version 0xffffffff, and a declared total length below the 12-byte header.
    let mut bytes = b"glTF\xff\xff\xff\xff\x02\x00\x00\x00".to_vec();
    bytes.extend_from_slice(b"\x8c\x19\x00\x00JSON{\"asset\":{\"version\":\"2.0\"}}");
    for length in [0u32, 2, 11] {
        bytes[8..12].copy_from_slice(&length.to_le_bytes());
        let err = load_gltf_slice(&bytes, Path::new("short.glb")).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("short.glb") && msg.contains("GLB header"),
            "{msg}"
        );
    }
}

#[test]
fn required_unsupported_extension_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("draco.gltf");
    std::fs::write(
        &path,
        r#"{"asset":{"version":"2.0"},"extensionsUsed":["KHR_draco_mesh_compression"],
           "extensionsRequired":["KHR_draco_mesh_compression"],"scenes":[{"nodes":[]}],"scene":0}"#,
    )
    .unwrap();
    let err = load_gltf(&path).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(err, TracerError::UnsupportedExtension { .. }),
        "{msg}"
    );
    assert!(
        msg.contains("KHR_draco_mesh_compression") && msg.contains("draco.gltf"),
        "{msg}"
    );
}

#[test]
fn missing_file_and_garbage_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.gltf");
    assert!(
        load_gltf(&missing)
            .unwrap_err()
            .to_string()
            .contains("nope.gltf")
    );
    let bad = dir.path().join("bad.glb");
    std::fs::write(&bad, b"glTF\x02\x00\x00\x00garbage").unwrap();
    let err = load_gltf(&bad).unwrap_err();
    assert!(
        matches!(err, TracerError::Gltf { .. }) && err.to_string().contains("bad.glb"),
        "{err}"
    );
}

/// A data-URI triangle under a node with a mirroring scale: the winding flips back, normals
/// follow the inverse transpose, and the light and camera take the node transforms.
#[test]
fn embedded_buffer_mirrored_node_light_and_camera() {
    // Positions (0,0,0), (1,0,0), (0,1,0) as little-endian f32; normals all +Z.
    let mut bin = Vec::new();
    for v in [
        0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0,
    ] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    let b64 = base64_encode(&bin);
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},
        "extensionsUsed":["KHR_lights_punctual"],
        "extensions":{{"KHR_lights_punctual":{{"lights":[{{"type":"point","intensity":5.0,"color":[1,0.5,0.25]}}]}}}},
        "buffers":[{{"byteLength":72,"uri":"data:application/octet-stream;base64,{b64}"}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":36}}],
        "accessors":[
          {{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
          {{"bufferView":1,"componentType":5126,"count":3,"type":"VEC3"}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}}}}]}}],
        "cameras":[{{"type":"perspective","name":"cam","perspective":{{"yfov":0.5,"znear":0.1}}}}],
        "nodes":[
          {{"mesh":0,"scale":[-2,1,1],"children":[1,2]}},
          {{"light":0,"extensions":{{"KHR_lights_punctual":{{"light":0}}}},"translation":[0,3,0]}},
          {{"camera":0,"translation":[0,0,4]}}],
        "scenes":[{{"nodes":[0]}}],"scene":0}}"#
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tri.gltf");
    std::fs::write(&path, json).unwrap();
    let scene = load_gltf(&path).unwrap();
    assert_eq!(scene.triangles.len(), 1);
    let t = scene.triangles[0];
    // Mirrored in x: the geometric normal must still agree with the (transformed) normals, +Z.
    assert!((t.ng - Vec3::Z).length() < 1e-6, "{}", t.ng);
    for &i in &t.v {
        assert!((scene.vertices[i as usize].n - Vec3::Z).length() < 1e-6);
    }
    let xs: Vec<f32> =
        t.v.iter()
            .map(|&i| scene.vertices[i as usize].p.x)
            .collect();
    assert!(xs.contains(&-2.0));
    // The light's node inherits the mirror; position (0,3,0) is unaffected by it.
    match scene.lights[0] {
        PunctualLight::Point {
            position,
            intensity,
        } => {
            assert!((position - Vec3::new(0.0, 3.0, 0.0)).length() < 1e-6);
            assert_eq!(intensity, Vec3::new(5.0, 2.5, 1.25));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(scene.cameras.len(), 1);
    assert_eq!(scene.cameras[0].name.as_deref(), Some("cam"));
    assert!(
        (scene.cameras[0].to_world.w_axis.truncate() - Vec3::new(0.0, 0.0, 4.0)).length() < 1e-6
    );
}

fn base64_encode(data: &[u8]) -> String {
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
