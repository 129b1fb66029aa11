//! glTF / GLB scene loading on arbitrary bytes (`tracer::loader::load_gltf_slice`, the in-memory
//! twin of `load_gltf`): never panics, and a scene it accepts is internally consistent.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(scene) = tracer::loader::load_gltf_slice(data, Path::new("fuzz.glb")) else {
        return;
    };
    let nv = scene.vertices.len();
    for t in &scene.triangles {
        assert!(
            t.v.iter().all(|&i| (i as usize) < nv),
            "vertex index out of range"
        );
        assert!(
            (t.material as usize) < scene.materials.len(),
            "material out of range"
        );
    }
});
